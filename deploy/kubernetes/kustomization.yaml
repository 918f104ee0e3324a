# kubectl apply -k deploy/kubernetes   (after creating the two Secrets; see
# secret.example.yaml and deployment.yaml). The example Secret is left out
# on purpose: applied, it would replace the real URL with a placeholder.
apiVersion: kustomize.config.k8s.io/v1beta1
kind: Kustomization
# namespace: rmuq
resources:
  - deployment.yaml
  - service.yaml
images:
  # The image built for your site (rmuq-server and grpc_health_probe in it).
  - name: registry.example.org/rmuq/rmuq-server
    newTag: "0.1.0"
