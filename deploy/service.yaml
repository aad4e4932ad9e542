apiVersion: v1
kind: Service
metadata:
  name: plantbranch
spec:
  type: ClusterIP
  selector:
    app.kubernetes.io/name: plantbranch
  ports:
    - name: http
      port: 80
      targetPort: http
      protocol: TCP
