# TLS between every node of the cluster of docker-compose.yml: for workers on other hosts. Every
# comm port (scheduler, workers, their nannies) speaks TLS with certificates of one CA, and a client
# without one is refused; the HTTP ports (dashboard, health, metrics), which TLS does not cover, stay
# on the loopback. With certificates in ./certs (README "A cluster of several hosts"):
#
#   SCHEDULER_HOST=0.0.0.0 docker compose -f docker-compose.yml -f docker-compose.tls.yml up -d --build
#   docker compose -f docker-compose.yml -f docker-compose.tls.yml run --rm submit \
#       dispersion submit scenarios/atlas_centaur_ascent.toml --samples 100000
#
# A worker on another host: the same image (or `pip install .` and dask's pinned version), with
#   dask worker tls://SCHEDULER-HOST:8786 --tls-ca-file ca.pem --tls-cert worker.pem --tls-key worker.key \
#       --host THIS-HOST --dashboard-address 127.0.0.1:0 --nthreads 1

x-tls: &tls
  - ./certs:/certs:ro

x-client-tls: &client-tls
  DISPERSION_SCHEDULER: tls://scheduler:8786
  DISPERSION_TLS_CA: /certs/ca.pem
  DISPERSION_TLS_CERT: /certs/client.pem
  DISPERSION_TLS_KEY: /certs/client.key

services:
  scheduler:
    command: ["dask", "scheduler", "--protocol", "tls", "--host", "0.0.0.0", "--port", "8786",
              "--dashboard-address", ":8787",
              "--tls-ca-file", "/certs/ca.pem", "--tls-cert", "/certs/scheduler.pem", "--tls-key", "/certs/scheduler.key"]
    volumes: *tls

  worker:
    command: ["dask", "worker", "tls://scheduler:8786", "--nthreads", "1", "--nworkers", "1",
              "--dashboard-address", "127.0.0.1:0",
              "--tls-ca-file", "/certs/ca.pem", "--tls-cert", "/certs/worker.pem", "--tls-key", "/certs/worker.key"]
    volumes: *tls

  submit:
    environment:
      <<: *client-tls
      DISPERSION_RESULTS: /results
    volumes: *tls

  nightly:
    environment: *client-tls
    volumes: *tls
