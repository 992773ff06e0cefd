# fflightd replicas. The drain: on SIGTERM fflightd stops accepting, answers
# what it accepted within --grace-period (30 s) and exits; the preStop pause
# lets the endpoints controller and kube-proxy take the pod out of rotation
# before that, and terminationGracePeriodSeconds covers both with a margin.
apiVersion: apps/v1
kind: Deployment
metadata:
  name: fflightd
  labels:
    app.kubernetes.io/name: fflightd
spec:
  replicas: 3
  revisionHistoryLimit: 5
  selector:
    matchLabels:
      app.kubernetes.io/name: fflightd
  strategy:
    type: RollingUpdate
    rollingUpdate:
      maxSurge: 1
      maxUnavailable: 0   # a new pod is ready before an old one drains
  template:
    metadata:
      labels:
        app.kubernetes.io/name: fflightd
      annotations:
        prometheus.io/scrape: "true"
        prometheus.io/port: "9100"
        prometheus.io/path: /metrics
    spec:
      terminationGracePeriodSeconds: 45   # preStop 5 s + --grace-period 30 s + margin
      securityContext:
        runAsNonRoot: true
        runAsUser: 10001    # the image's fflight user
        runAsGroup: 10001
        fsGroup: 10001      # lets it read the token Secret (mode 0440, group fsGroup)
        seccompProfile:
          type: RuntimeDefault
      topologySpreadConstraints:
        - maxSkew: 1
          topologyKey: kubernetes.io/hostname
          whenUnsatisfiable: ScheduleAnyway
          labelSelector:
            matchLabels:
              app.kubernetes.io/name: fflightd
      containers:
        - name: fflightd
          image: fflight
          imagePullPolicy: IfNotPresent
          env:
            - name: FFLIGHT_LISTEN
              value: 0.0.0.0:7878
            - name: FFLIGHT_METRICS_LISTEN
              value: 0.0.0.0:9100
            - name: FFLIGHT_TOKEN_FILE
              value: /run/secrets/fflight/token
            - name: FFLIGHT_GRACE_PERIOD
              value: 30s
          ports:
            - name: jobs
              containerPort: 7878
              protocol: TCP
            - name: metrics
              containerPort: 9100
              protocol: TCP
          # The first start builds the kernels (tens of seconds on two cores;
          # /var/cache/pocl keeps them for the container's restarts): up to
          # 180 s before liveness counts.
          startupProbe:
            httpGet:
              path: /healthz
              port: metrics
            periodSeconds: 2
            failureThreshold: 90
          livenessProbe:
            httpGet:
              path: /healthz
              port: metrics
            periodSeconds: 5
            timeoutSeconds: 3
            failureThreshold: 3
          # Ready once the devices are warm and until the drain begins.
          readinessProbe:
            httpGet:
              path: /readyz
              port: metrics
            periodSeconds: 2
            timeoutSeconds: 2
            failureThreshold: 1
          lifecycle:
            preStop:
              exec:
                command: ["sleep", "5"]
          resources:
            requests:
              cpu: "1"
              memory: 1Gi
            limits:
              cpu: "2"
              memory: 6Gi   # a 16M-vertex job's buffers, colors and pools
          securityContext:
            allowPrivilegeEscalation: false
            readOnlyRootFilesystem: true
            capabilities:
              drop: ["ALL"]
          volumeMounts:
            - name: token
              mountPath: /run/secrets/fflight
              readOnly: true
            - name: pocl-cache
              mountPath: /var/cache/pocl
            - name: run
              mountPath: /run/fflightd
            - name: tmp
              mountPath: /tmp
      volumes:
        - name: token
          secret:
            secretName: fflight-token
            defaultMode: 0440
        - name: pocl-cache
          emptyDir: {}
        - name: run
          emptyDir:
            medium: Memory
        - name: tmp
          emptyDir: {}
