# Every ready pod's own address in DNS (fflightd-pods.<namespace>.svc): for
# clients that spread over the pods themselves, e.g.
#   fflight light BIG.ply --server "$(getent ahostsv4 fflightd-pods | awk '{print $1":7878"}' | sort -u | paste -sd,)"
apiVersion: v1
kind: Service
metadata:
  name: fflightd-pods
  labels:
    app.kubernetes.io/name: fflightd
spec:
  clusterIP: None
  publishNotReadyAddresses: false
  selector:
    app.kubernetes.io/name: fflightd
  ports:
    - name: jobs
      port: 7878
      targetPort: jobs
