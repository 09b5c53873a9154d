# A PostgreSQL for trying Facet out (one instance, a volume per pod). In production, point
# FACET_DATABASE_URL at the PostgreSQL you already run. Image: docker/postgres/Dockerfile.
apiVersion: v1
kind: Service
metadata:
  name: facet-postgres
  labels: {app.kubernetes.io/name: facet-postgres}
spec:
  selector: {app.kubernetes.io/name: facet-postgres}
  ports:
    - {name: postgres, port: 5432, targetPort: 5432}
---
apiVersion: apps/v1
kind: StatefulSet
metadata:
  name: facet-postgres
  labels: {app.kubernetes.io/name: facet-postgres}
spec:
  serviceName: facet-postgres
  replicas: 1
  selector:
    matchLabels: {app.kubernetes.io/name: facet-postgres}
  template:
    metadata:
      labels: {app.kubernetes.io/name: facet-postgres}
    spec:
      securityContext: {runAsUser: 999, runAsGroup: 999, fsGroup: 999}  # the image's postgres user
      containers:
        - name: postgres
          image: localhost/facet-postgres:latest
          imagePullPolicy: IfNotPresent
          ports:
            - {name: postgres, containerPort: 5432}
          env:
            - name: POSTGRES_PASSWORD
              valueFrom: {secretKeyRef: {name: facet-db, key: POSTGRES_PASSWORD}}
          readinessProbe:
            exec: {command: ["/usr/lib/postgresql/15/bin/pg_isready", "-h", "127.0.0.1", "-U", "facet"]}
            periodSeconds: 5
          livenessProbe:
            exec: {command: ["/usr/lib/postgresql/15/bin/pg_isready", "-h", "127.0.0.1", "-U", "facet"]}
            initialDelaySeconds: 30
            periodSeconds: 10
          volumeMounts:
            - {name: data, mountPath: /var/lib/postgresql/data}
          resources:
            requests: {cpu: 250m, memory: 256Mi}
            limits: {memory: 1Gi}
  volumeClaimTemplates:
    - metadata: {name: data}
      spec:
        accessModes: [ReadWriteOnce]
        resources:
          requests: {storage: 10Gi}
