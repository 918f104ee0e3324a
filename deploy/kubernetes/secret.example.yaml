# EXAMPLE ONLY: the database URL every rmuq-server replica connects with.
# Do not commit a real password. Copy this file out of the repository, put
# the real URL in, and apply it on its own:
#   kubectl apply -n rmuq -f my-secret.yaml
# or make the Secret without any file:
#   kubectl create secret generic rmuq-db -n rmuq \
#     --from-literal=url='postgres://rmuq:PASSWORD@HOST:5432/rmuq?sslmode=require'
# A password with characters a URL reserves (@ : / ? # %) is written with
# each of them as %XX. kustomization.yaml leaves this file out, so that
# `kubectl apply -k` never overwrites the real Secret with this example.
apiVersion: v1
kind: Secret
metadata:
  name: rmuq-db
  labels:
    app.kubernetes.io/name: rmuq-server
type: Opaque
stringData:
  # sslmode=require: the network between the pods and PostgreSQL carries
  # the studies and the password's SCRAM exchange; encrypt it.
  url: "postgres://rmuq:CHANGE-ME@postgres.example.internal:5432/rmuq?sslmode=require"
