# Facet's replicas: a Deployment (each pod's name is its replica id, so a restarted
# container takes its own jobs back), a Service in front, and a PodDisruptionBudget that
# keeps two of three up through node drains. Image: docker/Dockerfile.
apiVersion: apps/v1
kind: Deployment
metadata:
  name: facet
  labels: {app.kubernetes.io/name: facet}
spec:
  replicas: 3
  selector:
    matchLabels: {app.kubernetes.io/name: facet}
  strategy:
    type: RollingUpdate
    rollingUpdate: {maxUnavailable: 1, maxSurge: 1}
  template:
    metadata:
      labels: {app.kubernetes.io/name: facet}
    spec:
      terminationGracePeriodSeconds: 30
      containers:
        - name: facet
          image: localhost/facet:latest
          imagePullPolicy: IfNotPresent
          ports:
            - {name: http, containerPort: 8080}
          envFrom:
            - configMapRef: {name: facet-config}
          env:
            - name: FACET_DATABASE_URL
              valueFrom: {secretKeyRef: {name: facet-db, key: FACET_DATABASE_URL}}
            - name: FACET_REPLICA_ID
              valueFrom: {fieldRef: {fieldPath: metadata.name}}
          # Ready: the replica and its store answer. Live: the process answers (a database
          # outage makes every replica unready, but restarts none of them).
          readinessProbe:
            httpGet: {path: /healthz, port: http}
            periodSeconds: 5
            failureThreshold: 2
          livenessProbe:
            httpGet: {path: "/healthz?live=1", port: http}
            initialDelaySeconds: 10
            periodSeconds: 10
            failureThreshold: 3
          volumeMounts:
            - {name: cache, mountPath: /data}
          resources:
            requests: {cpu: "1", memory: 1Gi}
            limits: {memory: 8Gi}
      volumes:
        - name: cache
          emptyDir: {}
---
apiVersion: v1
kind: Service
metadata:
  name: facet
  labels: {app.kubernetes.io/name: facet}
spec:
  selector: {app.kubernetes.io/name: facet}
  ports:
    - {name: http, port: 80, targetPort: http}
---
apiVersion: policy/v1
kind: PodDisruptionBudget
metadata:
  name: facet
  labels: {app.kubernetes.io/name: facet}
spec:
  minAvailable: 2
  selector:
    matchLabels: {app.kubernetes.io/name: facet}
