"""Property-based tests of every sounding reader and of the store's import (issue 23 point 11):
whatever a file holds, it is read, or refused with a WindFormatError naming it, and an import
either adds its profiles whole or leaves the store as it was: never a traceback, never a
partial write. The files are real soundings (tests/data) cut, spliced and garbled at random."""
import gzip
import re
import tempfile
from pathlib import Path

import numpy as np
from hypothesis import strategies as st

from dispersion.errors import WindFormatError
from dispersion.winds.formats import read_file
from dispersion.winds.store import WindStore, import_files

DATA = Path(__file__).resolve().parents[1] / "data"


def uwyo_csv(listed):
    """The TEXT:LIST sounding as UWyo's TEXT:CSV (the reader's test builds it the same way)."""
    rows = ["PRES,HGHT,TEMP,DWPT,RELH,MIXR,DRCT,SKNT,THTA,THTE,THTV", "hPa,m,C,C,%,g/kg,deg,knot,K,K,K"]
    for line in listed.splitlines():
        f = [line[7 * k:7 * k + 7].strip() for k in range(11)]
        if f[0] and f[0].replace(".", "").isdigit() and f[1].isdigit():
            rows.append(",".join(f))
    return "\n".join(rows) + "\n"


def plain_csv(listed):
    rows = [",".join([line[7:14].strip(), line[49:56].strip(), line[42:49].strip()]) for line in listed.splitlines()
            if line[:7].strip().replace(".", "").isdigit() and line[42:56].split()]
    return ("# station: 94610\n# time_utc: 2014-02-03T00:00:00Z\n# latitude: -31.93\n# altitude: geopotential\n"
            "altitude_m,speed_kt,direction_deg\n" + "\n".join(rows) + "\n")


LISTED = (DATA / "uwyo_perth" / "94610_2014020300.html").read_text()
#: (file name, text, the reader that reads it): one real sounding per reader
SEEDS = [
    ("94610_2014020300.html", LISTED, "uwyo_list"),
    ("94610.2014020300.txt", re.sub(r"<[^>]*>", "", LISTED), "uwyo_list"),      # the page, HTML stripped
    ("94610.2014020300.csv", uwyo_csv(LISTED), "uwyo_csv"),
    ("perth.csv", plain_csv(LISTED), "csv"),
    ("USM00074794-data.txt", (DATA / "igra2" / "USM00074794-1950-02-04.txt").read_text(), "igra2"),
    ("03040922.XMR", (DATA / "sharppy" / "03040922.XMR").read_text(), "sharppy"),
]

#: what a careless or hostile edit puts in: the formats' own characters, and anything at all
PIECES = st.one_of(st.text(alphabet="0123456789.,-+ eE\n\t%#:/<>HZ", max_size=24), st.text(max_size=12))
EDIT = st.tuples(st.sampled_from(["delete", "insert", "replace line", "cut", "repeat line", "swap lines"]),
                 st.floats(0, 1), st.floats(0, 1), PIECES)


def edited(text, edits):
    for kind, a, b, piece in edits:
        i, j = sorted((int(a * len(text)), int(b * len(text))))
        lines = text.splitlines(keepends=True) or [""]
        k, m = int(a * (len(lines) - 1)), int(b * (len(lines) - 1))
        if kind == "delete":
            text = text[:i] + text[j:]
        elif kind == "insert":
            text = text[:i] + piece + text[i:]
        elif kind == "cut":
            text = text[:i]
        else:
            if kind == "replace line":
                lines[k] = piece + "\n"
            elif kind == "repeat line":
                lines.insert(k, lines[k])
            else:
                lines[k], lines[m] = lines[m], lines[k]
            text = "".join(lines)
    return text


def check_file(seed, edits, compress, raw):
    name, text, reader = SEEDS[seed]
    data = raw if raw is not None else edited(text, edits).encode("utf-8", "surrogatepass")
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / (name + (".gz" if compress else ""))
        path.write_bytes(gzip.compress(data, mtime=0) if compress else data)
        try:
            fmt, profiles = read_file(path)
        except WindFormatError as e:
            assert e.path == str(path), e
            profiles = None
        else:
            for p in profiles:
                assert p.format == fmt and len(p.altitude_m) == len(p.u_ms) == len(p.v_ms)
                assert p.station.isprintable()
        store = WindStore(Path(tmp) / "store")
        report = import_files([path], store)
        assert ("error" in report["files"][0]) == (profiles is None)
        stored = store.profiles()
        new = [r for r in report["profiles"] if r["new"]]
        assert len(stored) == len({r["profile_id"] for r in new}) and stored.profile_id.is_unique
        assert not (Path(tmp) / "store" / ".staging").exists() or not any((Path(tmp) / "store" / ".staging").iterdir())
        accepted = set(stored.profile_id[stored.accepted])
        grid = store.grid()
        assert set(grid.profile_id) == accepted                # every accepted profile whole on the grid
        assert np.all(np.isfinite(grid[["altitude_m", "u_ms", "v_ms"]].to_numpy()))


def test_any_file_is_read_or_refused_and_imports_whole(fuzz):
    fuzz(check_file, st.integers(0, len(SEEDS) - 1), st.lists(EDIT, min_size=1, max_size=4), st.booleans(),
         st.one_of(st.none(), st.none(), st.none(), st.binary(max_size=200)))


def test_the_seeds_themselves_are_read_by_their_readers():
    """What the fuzzing starts from is what each reader reads: a property that never gets past a
    refusal would prove nothing."""
    with tempfile.TemporaryDirectory() as tmp:
        for name, text, reader in SEEDS:
            path = Path(tmp) / name
            path.write_text(text)
            fmt, profiles = read_file(path)
            assert fmt == reader and profiles and max(len(p.altitude_m) for p in profiles) >= 4, name
