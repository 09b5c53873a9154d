# A PostgreSQL for trying Facet's cluster out (docker/compose.cluster.yaml, deploy/k8s/):
# Debian's postgresql-15 on debian:bookworm-slim. Production deployments bring their own.
#   docker build -f docker/postgres/Dockerfile -t facet-postgres .
FROM debian:bookworm-slim
# A fixed uid/gid (999) for the postgres user, so a pod's securityContext can name it.
RUN groupadd --system --gid 999 postgres \
 && useradd --system --uid 999 --gid postgres --home-dir /var/lib/postgresql --shell /bin/bash postgres \
 && apt-get update \
 && DEBIAN_FRONTEND=noninteractive apt-get install -y --no-install-recommends postgresql-15 \
 && apt-get clean \
 && rm -rf /var/lib/apt/lists/* /var/cache/apt/* /var/log/apt /var/log/dpkg.log \
 && mkdir -p /var/lib/postgresql/data /run/postgresql \
 && chown -R postgres:postgres /var/lib/postgresql /run/postgresql
COPY docker/postgres/entrypoint.sh /usr/local/bin/facet-postgres
ENV PGDATA=/var/lib/postgresql/data/pgdata \
    POSTGRES_USER=facet \
    POSTGRES_DB=facet \
    POSTGRES_PASSWORD=
USER postgres
VOLUME ["/var/lib/postgresql/data"]
EXPOSE 5432
HEALTHCHECK --interval=5s --timeout=3s --retries=10 CMD ["/usr/lib/postgresql/15/bin/pg_isready", "-h", "127.0.0.1", "-U", "facet"]
STOPSIGNAL SIGINT
ENTRYPOINT ["/usr/local/bin/facet-postgres"]
