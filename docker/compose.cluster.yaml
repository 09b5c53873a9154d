# Facet as a cluster on one host: PostgreSQL, three identical replicas, nginx in front.
#   FACET_DB_PASSWORD=... docker compose -f docker/compose.cluster.yaml up -d --build
#   podman-compose -f docker/compose.cluster.yaml up -d          (scripts/test-container)
# The API is at http://127.0.0.1:8080 (nginx); any replica may stop, the others go on, and
# a job whose replica died runs on another after FACET_LEASE_SECONDS.
version: "3.8"

x-facet: &facet
  build:
    context: ..
    dockerfile: docker/Dockerfile
  image: localhost/facet:latest
  depends_on: [postgres]
  restart: unless-stopped
  stop_grace_period: 15s
  networks: [cluster]

x-facet-env: &facet-env
  FACET_STORE: postgres
  FACET_DATABASE_URL: postgresql://facet:${FACET_DB_PASSWORD:-facet-trial}@postgres:5432/facet
  FACET_LEASE_SECONDS: "15"
  FACET_STORE_WAIT: "120"
  FACET_QUIET_LOG: "1"

services:
  postgres:
    build:
      context: ..
      dockerfile: docker/postgres/Dockerfile
    image: localhost/facet-postgres:latest
    environment:
      POSTGRES_PASSWORD: ${FACET_DB_PASSWORD:-facet-trial}
    volumes:
      - facet-pg:/var/lib/postgresql/data
    networks: [cluster]
    restart: unless-stopped

  facet-1:
    <<: *facet
    environment:
      <<: *facet-env
      FACET_REPLICA_ID: facet-1
    volumes: [facet-cache-1:/data]
  facet-2:
    <<: *facet
    environment:
      <<: *facet-env
      FACET_REPLICA_ID: facet-2
    volumes: [facet-cache-2:/data]
  facet-3:
    <<: *facet
    environment:
      <<: *facet-env
      FACET_REPLICA_ID: facet-3
    volumes: [facet-cache-3:/data]

  nginx:
    build:
      context: ..
      dockerfile: docker/nginx/Dockerfile
    image: localhost/facet-nginx:latest
    depends_on: [facet-1, facet-2, facet-3]
    ports:
      - "127.0.0.1:${FACET_CLUSTER_PORT:-8080}:8080"
    networks: [cluster]
    restart: unless-stopped

networks:
  cluster: {}

volumes:
  facet-pg:
  facet-cache-1:
  facet-cache-2:
  facet-cache-3:
