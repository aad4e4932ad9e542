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
          # The service plans its memory from this limit (read from the cgroup; README, Deployment):
          # 96 MiB reserve + 256 connections x 408 KiB + 6 admitted bodies x 2 x 20 MiB = 438 MiB, the
          # rest a pixel budget of 144 MP at 8 B a pixel (three default 40 MP analyses at once, or one
          # paper analysis of 40 MP beside a default one), whatever PLANTBRANCH_WORKERS says. The
          # request is the usual load: the reserve, the connections, two bodies and two 12 MP photos
          # decoding (~470 MiB).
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
