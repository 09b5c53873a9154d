# docker compose -f docker/compose.yaml up -d    (or podman-compose)
# The API on http://127.0.0.1:8080; data in the named volume facet-data.
services:
  facet:
    build:
      context: ..
      dockerfile: docker/Dockerfile
    image: facet:latest
    ports:
      - "127.0.0.1:8080:8080"   # loopback only; put a TLS proxy in front to publish it
    volumes:
      - facet-data:/data
    environment:
      FACET_WORKERS: "0"             # 0: one per core
      FACET_MAX_UPLOAD_BYTES: "536870912"
      FACET_MAX_JOB_SECONDS: "3600"
      FACET_RETENTION_DAYS: "30"
      # FACET_API_KEYS: "key-one,key-two"   # set to require Authorization: Bearer <key> on /v1
    healthcheck:
      test: ["CMD", "bash", "-c", "exec 3<>/dev/tcp/127.0.0.1/8080 && printf 'GET /healthz HTTP/1.0\\r\\n\\r\\n' >&3 && grep -q ok <&3"]
      interval: 10s
      timeout: 3s
      retries: 3
      start_period: 5s
    restart: unless-stopped
    stop_grace_period: 10s
    deploy:
      resources:
        limits:
          cpus: "2"
          memory: 4g
volumes:
  facet-data:
