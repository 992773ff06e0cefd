# fflight on Kubernetes: `kubectl apply -k deploy/kubernetes` (see README.md,
# "On Kubernetes"). The token Secret is not generated here (no secret is
# committed): create it first,
#   kubectl create secret generic fflight-token --from-file=token=token.txt
# and set the image with `kustomize edit set image fflight=REGISTRY/fflight:TAG`
# or an overlay.
apiVersion: kustomize.config.k8s.io/v1beta1
kind: Kustomization
resources:
  - deployment.yaml
  - service.yaml
  - service-headless.yaml
  - pdb.yaml
  - hpa.yaml
images:
  - name: fflight
    newTag: latest
