# A dispersion cluster: one dask scheduler, WORKERS workers and a shared results volume, all from the
# image of this repository (Dockerfile, dask pinned by DASK_VERSION).
#
#   WORKERS=4 docker compose up -d --build
#   docker compose run --rm submit dispersion submit scenarios/atlas_centaur_ascent.toml --samples 100000
#
# The nightly job, as a service running every day at NIGHTLY_AT (UTC) on this cluster, with the
# shipped nightly.toml (new soundings go in ./inbox on the host):
#
#   docker compose --profile nightly up -d
#
# The scheduler (8786) and its dashboard (8787) are published on the host's loopback only. For workers
# on other hosts, run the cluster over TLS (docker-compose.tls.yml, README "A cluster of several
# hosts") and publish the scheduler beyond the loopback by asking for it: SCHEDULER_HOST=0.0.0.0.
# Without TLS, dask's protocol has no authentication: anyone who reaches the port runs code on it.
# Workers and the submitting client see the same /results and the same /opt/dispersion (scenarios,
# wind_profiles): a campaign's paths must be the same on every node. Mount your own wind store at the
# same path in every service (e.g. ./my_store:/winds) and pass --store /winds.

# dask settings of every node, as the embedded cluster's (dispersion.campaign.cluster.CLUSTER_CONFIG): no
# statistical profiler (it grows a worker's memory with every second of work), and the event-loop,
# memory and system monitors at intervals for long tasks rather than interactive ones
x-dask: &dask
  DASK_DISTRIBUTED__WORKER__PROFILE__ENABLED: "False"
  DASK_DISTRIBUTED__ADMIN__TICK__INTERVAL: "1s"
  DASK_DISTRIBUTED__WORKER__MEMORY__MONITOR_INTERVAL: "1s"
  DASK_DISTRIBUTED__ADMIN__SYSTEM_MONITOR__INTERVAL: "2s"

x-node: &node
  build:
    context: .
    args:
      DASK_VERSION: "2026.11.0"
  image: dispersion:dask-2026.11.0
  volumes:
    - results:/results
    # the nightly job's results and store, where nightly.toml puts them, on every node
    - results:/opt/dispersion/results
    - winds:/opt/dispersion/wind_store
  restart: unless-stopped

services:
  scheduler:
    <<: *node
    command: ["dask", "scheduler", "--host", "0.0.0.0", "--port", "8786", "--dashboard-address", ":8787"]
    environment: *dask
    ports:
      - "${SCHEDULER_HOST:-127.0.0.1}:${SCHEDULER_PORT:-8786}:8786"
      - "127.0.0.1:${DASHBOARD_PORT:-8787}:8787"

  worker:
    <<: *node
    command: ["dask", "worker", "tcp://scheduler:8786", "--nthreads", "1", "--nworkers", "1", "--no-dashboard"]
    environment: *dask
    depends_on: [scheduler]
    deploy:
      replicas: ${WORKERS:-2}

  submit:
    <<: *node
    profiles: ["client"]
    restart: "no"
    depends_on: [scheduler]
    entrypoint: []
    environment:
      DISPERSION_SCHEDULER: tcp://scheduler:8786
      DISPERSION_RESULTS: /results
    working_dir: /opt/dispersion
    command: ["dispersion", "--help"]

  nightly:
    <<: *node
    profiles: ["nightly"]
    depends_on: [scheduler, worker]
    entrypoint: []
    environment:
      DISPERSION_SCHEDULER: tcp://scheduler:8786
    working_dir: /opt/dispersion
    volumes:
      - results:/results
      - results:/opt/dispersion/results
      - winds:/opt/dispersion/wind_store
      - ./inbox:/opt/dispersion/inbox
    command: ["dispersion", "nightly", "nightly.toml", "--at", "${NIGHTLY_AT:-02:00}", "--quiet"]

volumes:
  results:
  winds:
