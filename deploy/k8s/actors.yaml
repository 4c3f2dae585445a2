# The actors: a Deployment whose replica count is the number of actors
# (`kubectl scale deployment windfarm-actor --replicas=16`). Each pod trusts the CA of the
# windfarm-tls Secret and sends the token of windfarm-token. On SIGTERM an actor abandons its
# episode (the learner re-issues it when its lease runs out) and exits 0 within 4 s.
apiVersion: apps/v1
kind: Deployment
metadata:
  name: windfarm-actor
  labels:
    app.kubernetes.io/name: windfarm-actor
spec:
  replicas: 4
  selector:
    matchLabels:
      app.kubernetes.io/name: windfarm-actor
  template:
    metadata:
      labels:
        app.kubernetes.io/name: windfarm-actor
    spec:
      terminationGracePeriodSeconds: 15
      securityContext:
        runAsNonRoot: true
        runAsUser: 10001
        runAsGroup: 10001
      containers:
        - name: actor
          image: windfarm-actor:latest
          imagePullPolicy: IfNotPresent
          args: ["work", "--envs", "1"]
          env:
            - name: WINDFARM_LEARNER
              value: https://windfarm-learner:50051
            - name: WINDFARM_TLS_CA
              value: /tls/ca.crt
            - name: WINDFARM_TOKEN
              valueFrom:
                secretKeyRef:
                  name: windfarm-token
                  key: WINDFARM_TOKEN
          resources:
            requests:
              cpu: "1"
              memory: 1Gi
            limits:
              memory: 2Gi
          volumeMounts:
            - name: tls
              mountPath: /tls
              readOnly: true
            - name: boxes
              mountPath: /cache/boxes
      volumes:
        - name: tls
          secret:
            secretName: windfarm-tls
            items:
              - key: ca.crt
                path: ca.crt
        # Turbulence boxes are generated once per pod; a node-wide hostPath or a shared volume
        # saves the generation when many actors share a node.
        - name: boxes
          emptyDir: {}
