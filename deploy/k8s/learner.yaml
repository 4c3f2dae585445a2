# The learner: a StatefulSet of one pod with a persistent volume for runs/ (checkpoints survive a
# rescheduled pod: `--resume-existing` continues the run), and its Service. TLS and the token come
# from the Secrets of deploy/k8s/README.md. On SIGTERM (pod deletion, node drain) the learner
# writes a stop checkpoint and exits 0 within seconds, well inside the grace period.
apiVersion: v1
kind: Service
metadata:
  name: windfarm-learner
  labels:
    app.kubernetes.io/name: windfarm-learner
  annotations:
    prometheus.io/scrape: "true"
    prometheus.io/port: "9100"
    prometheus.io/path: /metrics
spec:
  selector:
    app.kubernetes.io/name: windfarm-learner
  ports:
    - name: grpc
      port: 50051
      targetPort: grpc
    - name: metrics
      port: 9100
      targetPort: metrics
---
apiVersion: apps/v1
kind: StatefulSet
metadata:
  name: windfarm-learner
  labels:
    app.kubernetes.io/name: windfarm-learner
spec:
  serviceName: windfarm-learner
  replicas: 1
  selector:
    matchLabels:
      app.kubernetes.io/name: windfarm-learner
  template:
    metadata:
      labels:
        app.kubernetes.io/name: windfarm-learner
    spec:
      terminationGracePeriodSeconds: 60
      securityContext:
        runAsNonRoot: true
        runAsUser: 10001
        runAsGroup: 10001
        fsGroup: 10001
      containers:
        - name: learner
          image: windfarm-learner:latest
          imagePullPolicy: IfNotPresent
          # The embedded quick config; for another, add `--config=/config/run.toml` and mount a
          # ConfigMap holding run.toml at /config (README).
          args:
            - train
            - --listen=0.0.0.0:50051
            - --runs-dir=/runs
            - --metrics-listen=0.0.0.0:9100
            - --tls-cert=/tls/tls.crt
            - --tls-key=/tls/tls.key
            - --resume-existing
            - --threads=2
          env:
            - name: WINDFARM_TOKEN
              valueFrom:
                secretKeyRef:
                  name: windfarm-token
                  key: WINDFARM_TOKEN
          ports:
            - name: grpc
              containerPort: 50051
            - name: metrics
              containerPort: 9100
          readinessProbe:
            tcpSocket:
              port: grpc
            periodSeconds: 10
          livenessProbe:
            tcpSocket:
              port: grpc
            initialDelaySeconds: 30
            periodSeconds: 20
          resources:
            requests:
              cpu: "2"
              memory: 2Gi
            limits:
              memory: 8Gi
          volumeMounts:
            - name: runs
              mountPath: /runs
            - name: tls
              mountPath: /tls
              readOnly: true
      volumes:
        - name: tls
          secret:
            secretName: windfarm-tls
            items:
              - key: tls.crt
                path: tls.crt
              - key: tls.key
                path: tls.key
  volumeClaimTemplates:
    - metadata:
        name: runs
      spec:
        accessModes: ["ReadWriteOnce"]
        resources:
          requests:
            storage: 20Gi
