# One address for clients that want one: kube-proxy spreads connections (not
# jobs) over the ready pods.
apiVersion: v1
kind: Service
metadata:
  name: fflightd
  labels:
    app.kubernetes.io/name: fflightd
spec:
  type: ClusterIP
  selector:
    app.kubernetes.io/name: fflightd
  ports:
    - name: jobs
      port: 7878
      targetPort: jobs
    - name: metrics
      port: 9100
      targetPort: metrics
