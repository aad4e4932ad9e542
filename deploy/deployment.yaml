apiVersion: apps/v1
kind: Deployment
metadata:
  name: plantbranch
spec:
  replicas: 2
  selector:
    matchLabels:
      app.kubernetes.io/name: plantbranch
  strategy:
    type: RollingUpdate
    rollingUpdate:
      maxUnavailable: 0
      maxSurge: 1
  template:
    metadata:
      labels:
        app.kubernetes.io/name: plantbranch
    spec:
      # Longer than PLANTBRANCH_HEADER_TIMEOUT_MS (10 s) + PLANTBRANCH_BODY_TIMEOUT_MS (60 s) +
      # PLANTBRANCH_TIMEOUT_MS (30 s), so a request begun before SIGTERM is read and analysed
      # before the pod is killed.
      terminationGracePeriodSeconds: 105
      automountServiceAccountToken: false
      securityContext:
        runAsNonRoot: true
        runAsUser: 65532
        runAsGroup: 65532
        seccompProfile:
          type: RuntimeDefault
      containers:
        - name: plantbranch
          image: plantbranch:0.1.0
          imagePullPolicy: IfNotPresent
          args: ["serve"]
          ports:
            - name: http
              containerPort: 8080
              protocol: TCP
          envFrom:
            - configMapRef:
                name: plantbranch
          livenessProbe:
            httpGet:
              path: /healthz
              port: http
            periodSeconds: 10
            timeoutSeconds: 2
            failureThreshold: 3
          readinessProbe:
            httpGet:
              path: /readyz
              port: http
            periodSeconds: 5
            timeoutSeconds: 2
            failureThreshold: 2
          # Two workers. Peak RSS grows with the upload's pixels under preset=paper, which analyses at
          # full size: two 40 MP (PLANTBRANCH_MAX_PIXELS) paper requests at once took the server to
          # 913 MB VmHWM, 965 MB after three more (README, Deployment); 12 MP uploads under
          # bench/load.sh stay near 220 MB. Lower PLANTBRANCH_MAX_PIXELS with the limit (about
          # 11.5 MB a megapixel a worker).
          resources:
            requests:
              cpu: "2"
              memory: 512Mi
            limits:
              cpu: "2"
              memory: 1536Mi
          securityContext:
            allowPrivilegeEscalation: false
            readOnlyRootFilesystem: true
            capabilities:
              drop: ["ALL"]
