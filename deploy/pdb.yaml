apiVersion: policy/v1
kind: PodDisruptionBudget
metadata:
  name: plantbranch
spec:
  minAvailable: 1
  selector:
    matchLabels:
      app.kubernetes.io/name: plantbranch
