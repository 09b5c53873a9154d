# Facet's settings (every FACET_* variable of `facet serve --help`) and the database secret.
# Change the password before applying: kubectl apply -f deploy/k8s/
apiVersion: v1
kind: ConfigMap
metadata:
  name: facet-config
  labels: {app.kubernetes.io/name: facet}
data:
  FACET_STORE: postgres
  FACET_LEASE_SECONDS: "30"
  FACET_STORE_WAIT: "300"
  FACET_WORKERS: "0"
  FACET_MAX_UPLOAD_BYTES: "536870912"
  FACET_MAX_JOB_SECONDS: "3600"
  FACET_MAX_QUEUED_JOBS: "1000"
  FACET_RETENTION_DAYS: "30"
  FACET_SHUTDOWN_GRACE: "20"
  FACET_QUIET_LOG: "1"
---
apiVersion: v1
kind: Secret
metadata:
  name: facet-db
  labels: {app.kubernetes.io/name: facet}
type: Opaque
stringData:
  POSTGRES_PASSWORD: change-me
  FACET_DATABASE_URL: postgresql://facet:change-me@facet-postgres:5432/facet
  # FACET_API_KEYS: key-one,key-two
