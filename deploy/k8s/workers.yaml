# lvcal workers: a Deployment behind a headless Service, so the Service's DNS name resolves
# to every worker pod (the coordinator re-resolves it before every batch: scaling the
# Deployment up adds workers to a running calibration).
apiVersion: v1
kind: Service
metadata:
  name: lvcal-workers
  labels: {app: lvcal-worker}
spec:
  clusterIP: None
  selector: {app: lvcal-worker}
  ports:
    - name: grpc
      port: 50051
      targetPort: grpc
---
apiVersion: apps/v1
kind: Deployment
metadata:
  name: lvcal-worker
spec:
  replicas: 4
  selector:
    matchLabels: {app: lvcal-worker}
  template:
    metadata:
      labels: {app: lvcal-worker}
    spec:
      terminationGracePeriodSeconds: 60
      containers:
        - name: worker
          image: lvcal:latest
          command: ["/usr/local/bin/worker"]
          args: ["--listen", "0.0.0.0:50051", "--slots", "1", "--threads", "2", "--token-file", "/etc/lvcal/token"]
          ports:
            - name: grpc
              containerPort: 50051
          resources:
            requests: {cpu: "2", memory: 2Gi}
            limits: {cpu: "2", memory: 4Gi}
          readinessProbe:
            grpc: {port: 50051}
          volumeMounts:
            - {name: token, mountPath: /etc/lvcal, readOnly: true}
      volumes:
        - name: token
          secret: {secretName: lvcal-token}
