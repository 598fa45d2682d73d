"""docker-compose.yml and the Dockerfile: one image with one pinned dask, ports on the loopback only.

The machine that runs the tests has no container runtime; these checks read the files as
Compose and Docker would and hold them to what the README promises. (The stack itself was brought
up by hand with Docker 20.10 and Compose 2.26: a campaign, a worker killed in the middle of one,
and the nightly job; the mount-point check below is the one of those that failed.)
"""
import re
from pathlib import Path

import dask
import yaml

from dispersion.campaign.cluster import CLUSTER_CONFIG

ROOT = Path(__file__).resolve().parents[2]


def test_compose_file():
    doc = yaml.safe_load((ROOT / "docker-compose.yml").read_text())
    services = doc["services"]
    assert {"scheduler", "worker", "submit", "nightly"} <= set(services)
    pinned = re.search(r"ARG DASK_VERSION=(\S+)", (ROOT / "Dockerfile").read_text()).group(1)
    for name, s in services.items():
        assert s["build"]["args"]["DASK_VERSION"] == pinned, name            # the same dask on every node
        assert s["image"] == services["scheduler"]["image"], name
        assert "results:/results" in s["volumes"], name                       # the shared results volume
    assert services["scheduler"]["command"][:2] == ["dask", "scheduler"]
    assert services["worker"]["command"][:2] == ["dask", "worker"]
    assert "${WORKERS:-2}" in str(services["worker"]["deploy"]["replicas"])
    # the scheduler and workers have the embedded cluster's dask settings, as dask reads them from the environment
    for name in ("scheduler", "worker"):
        env = services[name]["environment"]
        with dask.config.set(dask.config.collect_env(env)):
            for key, value in CLUSTER_CONFIG.items():
                assert dask.config.get(key) == value, (name, key)
    ports = [defaults(p) for p in services["scheduler"]["ports"]]
    assert len(ports) == 2 and all(p.startswith("127.0.0.1:") for p in ports)       # unless asked otherwise
    assert not any("ports" in s for n, s in services.items() if n != "scheduler")
    assert "results" in doc["volumes"] and "winds" in doc["volumes"]
    # the nightly job sees its results and store where every worker does, and runs daily on the cluster
    nightly = services["nightly"]
    shared = set(services["worker"]["volumes"])
    assert {"results:/opt/dispersion/results", "winds:/opt/dispersion/wind_store"} <= shared & set(nightly["volumes"])
    assert nightly["command"][:3] == ["dispersion", "nightly", "nightly.toml"] and "--at" in nightly["command"]
    assert nightly["environment"]["DISPERSION_SCHEDULER"] == "tcp://scheduler:8786"


def defaults(text):
    """``text`` with Compose's ``${VAR:-default}`` taken at its default."""
    return re.sub(r"\$\{\w+:-([^}]*)\}", r"\1", text)


def test_tls_compose_file():
    """docker-compose.tls.yml: every comm port speaks TLS with the cluster's certificates, the
    workers' HTTP ports (no TLS) stay on their loopback, and the clients reach the scheduler over TLS."""
    base = yaml.safe_load((ROOT / "docker-compose.yml").read_text())["services"]
    tls = yaml.safe_load((ROOT / "docker-compose.tls.yml").read_text())["services"]
    assert set(tls) <= set(base)
    certs = lambda command, who: all(x in command for x in ("--tls-ca-file", "/certs/ca.pem", "--tls-cert",
                                                             f"/certs/{who}.pem", "--tls-key", f"/certs/{who}.key"))
    scheduler, worker = tls["scheduler"]["command"], tls["worker"]["command"]
    assert scheduler[:2] == ["dask", "scheduler"] and scheduler[scheduler.index("--protocol") + 1] == "tls"
    assert certs(scheduler, "scheduler") and certs(worker, "worker")
    assert worker[:3] == ["dask", "worker", "tls://scheduler:8786"]
    assert worker[worker.index("--dashboard-address") + 1].startswith("127.0.0.1:")
    for name in ("submit", "nightly"):
        env = tls[name]["environment"]
        assert env["DISPERSION_SCHEDULER"].startswith("tls://") and env["DISPERSION_TLS_CERT"] == "/certs/client.pem"
    assert all("./certs:/certs:ro" in s["volumes"] for s in tls.values())
    assert "ports" not in str(tls)                     # what is published stays the base file's, on the loopback


def test_mount_points_belong_to_the_service_user():
    """A new named volume takes its mount point's owner: the image must create it for its user.

    Without this the nightly job, running as the image's user, could not write its store.
    """
    doc = yaml.safe_load((ROOT / "docker-compose.yml").read_text())
    dockerfile = (ROOT / "Dockerfile").read_text().replace("\\\n", " ")
    user = re.search(r"^USER (\S+)", dockerfile, re.M).group(1)
    chowned = set(re.search(rf"chown {user} ([^&\n]+)", dockerfile).group(1).split())
    targets = {v.split(":")[1] for s in doc["services"].values() for v in s["volumes"]}
    assert targets and targets <= chowned, sorted(targets - chowned)
