"""No path escapes its root: ids that become file names are checked where they enter and where
they are joined, so a crafted store cannot make a campaign write outside its directories."""
import shutil
import subprocess
import sys
from pathlib import Path
from types import SimpleNamespace

import pyarrow as pa
import pyarrow.parquet as pq
import pytest

from dispersion.campaign.chunk import cache_path
from dispersion.errors import StoreError
from dispersion.results import CampaignError, child_path
from dispersion.winds.store import WindStore

ROOT = Path(__file__).resolve().parents[2]
EMBEDDED = ROOT / "wind_profiles" / "embedded"
ATLAS = ROOT / "scenarios" / "atlas_centaur_ascent.toml"


@pytest.mark.parametrize("part", ["../x", "../../etc/passwd", "/etc/passwd", "a/../../b", "..", ""])
def test_a_joined_name_stays_under_its_root(tmp_path, part):
    with pytest.raises(CampaignError, match="would leave"):
        child_path(tmp_path, part)
    assert child_path(tmp_path, "sweep-0", "0123456789abcdef.parquet").parent.parent == tmp_path.resolve()


def test_a_crafted_profile_id_cannot_leave_the_profile_cache(tmp_path):
    job = SimpleNamespace(cache=str(tmp_path / "cache"), profiles=("../../../outside",))
    with pytest.raises(CampaignError, match="would leave"):
        cache_path(job, 0, 0)


def crafted_store(tmp_path, bad_id):
    store = tmp_path / "store"
    shutil.copytree(EMBEDDED, store)
    part = sorted(store.glob("imports/*/profiles/*/*/part-0.parquet"))[0]
    t = pq.read_table(part)
    ids = t.column("profile_id").to_pylist()
    ids[0] = bad_id
    pq.write_table(t.set_column(t.schema.get_field_index("profile_id"), "profile_id", pa.array(ids)), part)
    return store, part


@pytest.mark.parametrize("bad_id", ["../../../escape", "0123456789ABCDEF", "x" * 16])
def test_a_store_with_a_crafted_id_is_refused_when_opened(tmp_path, bad_id):
    store, part = crafted_store(tmp_path, bad_id)
    with pytest.raises(StoreError, match="is not one the store writes") as e:
        WindStore(store).window()
    assert str(part) in str(e.value)
    r = subprocess.run([sys.executable, "-m", "dispersion", "submit", str(ATLAS), "--store", str(store), "--samples", "8",
                        "--results", str(tmp_path / "results"), "--quiet"], capture_output=True, text=True)
    assert r.returncode == 2 and str(part) in r.stderr and "Traceback" not in r.stderr
    assert len(r.stderr.strip().splitlines()) == 1
    assert not list(tmp_path.glob("**/escape*")) and not (tmp_path / "results").exists()   # nothing written
