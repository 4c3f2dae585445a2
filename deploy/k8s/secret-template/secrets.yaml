# The shape of the two Secrets the learner and actors read, for reference and validation only
# (it is not in deploy/k8s/ itself, so `kubectl apply -f deploy/k8s/` never overwrites real
# secrets with these empty values). Create the real ones from deploy/make-secrets.sh's files, as
# deploy/k8s/README.md shows.
apiVersion: v1
kind: Secret
metadata:
  name: windfarm-token
type: Opaque
stringData:
  WINDFARM_TOKEN: ""
---
apiVersion: v1
kind: Secret
metadata:
  name: windfarm-tls
type: kubernetes.io/tls
data:
  tls.crt: ""
  tls.key: ""
  ca.crt: ""
