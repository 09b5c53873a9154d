# nginx in front of Facet's replicas in docker/compose.cluster.yaml.
#   docker build -f docker/nginx/Dockerfile -t facet-nginx .
FROM debian:bookworm-slim
RUN apt-get update \
 && DEBIAN_FRONTEND=noninteractive apt-get install -y --no-install-recommends nginx-light \
 && apt-get clean \
 && rm -rf /var/lib/apt/lists/* /var/cache/apt/* /var/log/apt /var/log/dpkg.log \
 && ln -sf /dev/stderr /var/log/nginx/error.log
COPY docker/nginx/nginx.conf /etc/nginx/nginx.conf
COPY docker/nginx/entrypoint.sh /usr/local/bin/facet-nginx
EXPOSE 8080
STOPSIGNAL SIGQUIT
ENTRYPOINT ["/usr/local/bin/facet-nginx"]
