# More replicas when the pods' CPU (the lighting runs on it: PoCL's CPU
# device) averages over 70% of their request; slow to scale down, so that a
# burst's pods drain rather than flap.
apiVersion: autoscaling/v2
kind: HorizontalPodAutoscaler
metadata:
  name: fflightd
spec:
  scaleTargetRef:
    apiVersion: apps/v1
    kind: Deployment
    name: fflightd
  minReplicas: 3
  maxReplicas: 12
  metrics:
    - type: Resource
      resource:
        name: cpu
        target:
          type: Utilization
          averageUtilization: 70
  behavior:
    scaleDown:
      stabilizationWindowSeconds: 300
      policies:
        - type: Pods
          value: 1
          periodSeconds: 60
