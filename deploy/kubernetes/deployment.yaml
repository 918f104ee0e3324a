# rmuq-server replicas on one PostgreSQL database. Every replica shares the
# database's queue: a study created through any of them is claimed by one
# that has a free slot, and a replica that dies has its study taken over by
# another once its lease runs out. See docs/deploy.md.
#
# Before `kubectl apply -k deploy/kubernetes`, in the target namespace:
#   kubectl create secret generic rmuq-db --from-literal=url='postgres://…'
#       (or an edited copy of secret.example.yaml)
#   kubectl create secret tls rmuq-server-tls --cert=server.crt --key=server.key
#       (a certificate for the name clients dial, e.g. rmuq-server.rmuq.svc)
#
# The image must hold /usr/local/bin/rmuq-server and, for the readiness
# probe, /usr/local/bin/grpc_health_probe
# (https://github.com/grpc-ecosystem/grpc-health-probe).
apiVersion: apps/v1
kind: Deployment
metadata:
  name: rmuq-server
  labels:
    app.kubernetes.io/name: rmuq-server
spec:
  replicas: 3
  selector:
    matchLabels:
      app.kubernetes.io/name: rmuq-server
  strategy:
    type: RollingUpdate
    rollingUpdate:
      # A replica that stops gives its studies back to the queue; the
      # others carry on meanwhile.
      maxUnavailable: 1
      maxSurge: 1
  template:
    metadata:
      labels:
        app.kubernetes.io/name: rmuq-server
    spec:
      # A stop waits up to --shutdown-grace (30 s) for the running studies to
      # finish their window, then up to it again for client connections to
      # close, then closes the database: under 90 s, after which the kubelet
      # would SIGKILL the server and its studies would wait for their lease
      # to run out instead of going back to the queue at once.
      terminationGracePeriodSeconds: 90
      # The server never calls the Kubernetes API.
      automountServiceAccountToken: false
      securityContext:
        runAsNonRoot: true
        runAsUser: 10001
        runAsGroup: 10001
        # Gives the server's group read access to the mounted TLS key.
        fsGroup: 10001
        seccompProfile:
          type: RuntimeDefault
      # Replicas on different nodes where possible, so that one node's loss
      # takes one replica.
      topologySpreadConstraints:
        - maxSkew: 1
          topologyKey: kubernetes.io/hostname
          whenUnsatisfiable: ScheduleAnyway
          labelSelector:
            matchLabels:
              app.kubernetes.io/name: rmuq-server
      containers:
        - name: rmuq-server
          image: registry.example.org/rmuq/rmuq-server:0.1.0
          command: ["/usr/local/bin/rmuq-server"]
          # Kubernetes replaces $(NAME) in args with the env var below, so
          # the URL comes from the Secret and is not written here. rmuq-server
          # reads it from --db only (there is no environment variable for it).
          args:
            - --db=$(RMUQ_DB)
            # No Unix socket: nothing else in the pod would use it.
            - --no-socket
            # Off loopback the server insists on TLS for TCP: bearer tokens
            # must not cross the network in the clear.
            - --listen=0.0.0.0:50051
            - --tls-cert=/etc/rmuq/tls/tls.crt
            - --tls-key=/etc/rmuq/tls/tls.key
            # As many engine threads as the container's CPU limit.
            - --threads=$(RMUQ_THREADS)
            - --shutdown-grace=30
            # One JSON object per line, for the cluster's log collector.
            - --log-format=json
          env:
            - name: RMUQ_DB
              valueFrom:
                secretKeyRef:
                  name: rmuq-db
                  key: url
            - name: RMUQ_THREADS
              valueFrom:
                resourceFieldRef:
                  containerName: rmuq-server
                  resource: limits.cpu
                  divisor: "1"
            - name: RUST_LOG
              value: info
          ports:
            - name: grpc
              containerPort: 50051
              protocol: TCP
          # The server's grpc.health.v1 service turns NOT_SERVING while its
          # database fails and from the start of a shutdown, and SERVING
          # again when the database recovers: the replica leaves the Service
          # meanwhile. Kubernetes' built-in grpc probe speaks no TLS, so the
          # probe runs grpc_health_probe in the container against the TLS
          # listener on loopback; it checks health, not the certificate,
          # hence -tls-no-verify. (With --tls-client-ca, add
          # -tls-client-cert and -tls-client-key.) Health needs no token.
          readinessProbe:
            exec:
              command:
                - /usr/local/bin/grpc_health_probe
                - -addr=127.0.0.1:50051
                - -tls
                - -tls-no-verify
                - -service=rmuq.v1.Studies
            initialDelaySeconds: 2
            periodSeconds: 10
            timeoutSeconds: 5
            failureThreshold: 2
          # No liveness probe: NOT_SERVING means the database is failing,
          # which the server waits out and retries by itself (see
          # --store-retry-for); a restart would only drop its studies.
          resources:
            # Examples: size them to your studies. Requests equal to limits
            # make the pod Guaranteed (last to be evicted) and give it whole
            # cores; the limit's cores are also --threads above.
            requests:
              cpu: "4"
              # The running studies' samples and windows are held in memory:
              # memory grows with --max-running and the studies' samples.
              memory: 2Gi
            limits:
              cpu: "4"
              # Past this the kernel kills the server: its studies wait for
              # their lease to run out before another replica takes them.
              memory: 2Gi
          securityContext:
            allowPrivilegeEscalation: false
            readOnlyRootFilesystem: true
            capabilities:
              drop: ["ALL"]
          volumeMounts:
            - name: tls
              mountPath: /etc/rmuq/tls
              readOnly: true
      volumes:
        - name: tls
          secret:
            secretName: rmuq-server-tls
            # Owner and group (fsGroup) only.
            defaultMode: 0440
