# One image for every node of a dispersion cluster (scheduler, workers, the submitting client), so that
# dask, numpy and dispersion are the same versions everywhere. Built by docker-compose.yml.
FROM python:3.11-slim

ARG DASK_VERSION=2026.11.0
ENV PYTHONDONTWRITEBYTECODE=1 PIP_NO_CACHE_DIR=1 PIP_DISABLE_PIP_VERSION_CHECK=1 \
    OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 MKL_NUM_THREADS=1 NUMBA_CACHE_DIR=/tmp/numba

WORKDIR /opt/dispersion
COPY pyproject.toml README.md ./
COPY dispersion ./dispersion
COPY scenarios ./scenarios
COPY wind_profiles ./wind_profiles
COPY nightly.toml ./
# The volume mount points exist, owned by the user the services run as: a new named volume takes its
# mount point's owner, and the nightly job writes its store and results there.
RUN pip install . "dask==${DASK_VERSION}" "distributed==${DASK_VERSION}" \
    && useradd --create-home --uid 1000 dispersion \
    && mkdir -p /results /opt/dispersion/results /opt/dispersion/wind_store /opt/dispersion/inbox \
    && chown dispersion /results /opt/dispersion/results /opt/dispersion/wind_store /opt/dispersion/inbox
USER dispersion
