"""Property-based tests of the scenario loader through ``dispersion validate`` (issue 23 point
11): a scenario file garbled at random, or with any value of any key replaced by anything,
validates or is refused with exit status 2 and one line: never an internal error."""
import contextlib
import io
import tempfile
import tomllib
from pathlib import Path

from hypothesis import strategies as st

from dispersion.cli.exit_codes import ExitCode
from dispersion.cli.main import main

ROOT = Path(__file__).resolve().parents[2]
SCENARIOS = [(ROOT / "scenarios" / n).read_text() for n in ("seed_rigid_maxq.toml", "seed_slosh_staging.toml",
                                                             "seed_bending_liftoff.toml")]

VALUES = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True), st.integers(-2**70, 2**70), st.booleans(), st.text(max_size=12),
    st.lists(st.floats(allow_nan=False, width=32), max_size=4), st.just([]), st.just({}),
    st.dictionaries(st.text(max_size=6), st.floats(width=32), max_size=2))
EDIT = st.tuples(st.sampled_from(["delete line", "insert", "replace line"]), st.floats(0, 1),
                 st.text(alphabet="abcdefghijklmnopqrstuvwxyz_.=[]\"' 0123456789-+e\n", max_size=30))


def toml_value(v):
    """``v`` as TOML (floats that TOML cannot write, such as 1e400, do not arise: inf and nan can)."""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        return {"inf": "inf", "-inf": "-inf", "nan": "nan"}.get(repr(v), repr(v))
    if isinstance(v, int):
        return str(v)
    if isinstance(v, str):
        return '"' + v.encode("unicode_escape").decode().replace('"', '\\"') + '"'
    if isinstance(v, list):
        return "[" + ", ".join(map(toml_value, v)) + "]"
    return "{" + ", ".join(f"{toml_value(k)} = {toml_value(x)}" for k, x in v.items()) + "}"


def replaced(text, where, value):
    """The scenario with the value of one ``key = value`` line (chosen by ``where``) replaced."""
    lines = text.splitlines()
    keyed = [k for k, line in enumerate(lines) if "=" in line and not line.lstrip().startswith(("#", "["))]
    k = keyed[int(where * (len(keyed) - 1))]
    lines[k] = lines[k].split("=", 1)[0] + "= " + toml_value(value)
    return "\n".join(lines) + "\n"


def edited(text, edits):
    lines = text.splitlines()
    for kind, where, piece in edits:
        k = int(where * (len(lines) - 1))
        if kind == "delete line":
            del lines[k]
        elif kind == "insert":
            lines.insert(k, piece)
        else:
            lines[k] = piece
    return "\n".join(lines) + "\n"


def validate(text):
    """``dispersion validate`` of a scenario file holding ``text``: its exit status and standard error."""
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "scenario.toml"
        path.write_text(text)
        err = io.StringIO()
        with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
            status = main(["validate", str(path)])
    return status, err.getvalue()


def validates_or_refuses(text):
    status, err = validate(text)
    assert status in (ExitCode.OK, ExitCode.BAD_INPUT), err
    if status == ExitCode.BAD_INPUT:
        assert err.startswith("dispersion: error: ") and len(err.splitlines()) == 1
    else:
        tomllib.loads(text)                                  # it was a TOML file


def test_any_value_of_any_key(fuzz):
    fuzz(lambda s, where, value: validates_or_refuses(replaced(SCENARIOS[s], where, value)),
         st.integers(0, len(SCENARIOS) - 1), st.floats(0, 1), VALUES)


def test_any_garbled_scenario(fuzz):
    fuzz(lambda s, edits: validates_or_refuses(edited(SCENARIOS[s], edits)),
         st.integers(0, len(SCENARIOS) - 1), st.lists(EDIT, min_size=1, max_size=3))


def test_what_the_fuzzing_found():
    """Each input that once ended in an internal error, now validated or refused at its key."""
    rigid, slosh = SCENARIOS[0], SCENARIOS[1]
    line = lambda text, key: next(x for x in text.splitlines() if x.startswith(f"{key} ="))
    found = [
        (rigid.replace(line(rigid, "units"), "units = [1.0]"), "scenario.units: must be one of"),
        (rigid.replace(line(rigid, "l_c") + "\n", ""), None),              # mu_c stated: l_c not needed
        (slosh.replace(line(slosh, "omega"), "omega = 24515276100243.0"), "must be 0 or of magnitude 1e-12 to 1e+12"),
        (slosh.replace(line(slosh, "omega_c"), "omega_c = 1e20"), "omega_c: must be 0 or of magnitude"),
        (rigid.replace(line(rigid, "M"), "M = 5e-324"), "M: must be 0 or of magnitude"),
    ]
    for text, refusal in found:
        status, err = validate(text)
        assert status == (ExitCode.OK if refusal is None else ExitCode.BAD_INPUT), err
        assert refusal is None or refusal in err, err
