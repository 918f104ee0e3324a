# One stable address for clients inside the cluster:
#   rmuq --server https://rmuq-server.rmuq.svc:50051 --token-file TOKEN ...
# (the server certificate must name that host). Every replica serves the
# same queue from the same database, so whichever replica a connection lands
# on can create, watch, cancel or list any study; a ClusterIP balances
# connections, not calls, and that is enough here.
apiVersion: v1
kind: Service
metadata:
  name: rmuq-server
  labels:
    app.kubernetes.io/name: rmuq-server
spec:
  type: ClusterIP
  selector:
    app.kubernetes.io/name: rmuq-server
  ports:
    - name: grpc
      port: 50051
      targetPort: grpc
      protocol: TCP
      appProtocol: grpc
