"""One reader per wind-profile format; :func:`read_profiles` detects the format from content.

Readers take the text of a file and return a list of :class:`~dispersion.winds.profile.Profile`.
A garbled line raises :class:`~dispersion.errors.WindFormatError` naming file and line.
"""
import gzip
from pathlib import Path

from dispersion.errors import WindFormatError
from dispersion.winds.formats import igra2, plain_csv, sharppy, uwyo

READERS = {
    "igra2": igra2.parse_igra2,
    "uwyo_list": uwyo.parse_uwyo_list,
    "uwyo_csv": uwyo.parse_uwyo_csv,
    "sharppy": sharppy.parse_sharppy,
    "csv": plain_csv.parse_csv,
}


def read_text(path):
    """Decode a (possibly gzip'd) text file, refusing binary content."""
    path = Path(path)
    try:
        raw = path.read_bytes()
    except OSError as e:
        raise WindFormatError(path, None, f"cannot read file: {e.strerror}") from e
    if raw[:2] == b"\x1f\x8b":
        try:
            raw = gzip.decompress(raw)
        except (OSError, EOFError) as e:
            raise WindFormatError(path, None, f"truncated or corrupt gzip file ({e})") from e
    if not raw.strip():
        raise WindFormatError(path, None, "empty file")
    if b"\x00" in raw[:65536]:
        raise WindFormatError(path, None, "not a text file (NUL bytes)")
    try:
        return raw.decode("utf-8")
    except UnicodeDecodeError:
        return raw.decode("latin-1")


def detect_format(text, path="<text>"):
    """Name of the reader for ``text``, from its content.

    Raises
    ------
    WindFormatError
        When no reader recognises it.
    """
    head = text[:4000]
    lines = [ln for ln in head.splitlines() if ln.strip()]
    first = lines[0] if lines else ""
    if "%RAW%" in head:
        return "sharppy"
    if first.startswith("#") and len(first) >= 26 and first[1:12].strip() and first[13:17].isdigit():
        return "igra2"
    if "Observations at" in head and ("PRES" in head and "HGHT" in head):
        return "uwyo_list"
    lower = head.lower()
    if any(ln.lstrip().lower().startswith(("altitude_", "height_")) for ln in lines if not ln.startswith("#")):
        return "csv"
    if "pres" in lower and ("hght" in lower or "geopotential height" in lower) and "," in first:
        return "uwyo_csv"
    raise WindFormatError(path, 1, "unknown wind-profile format (expected IGRA v2, UWyo TEXT:LIST or "
                                   "TEXT:CSV, SHARPpy %RAW% or a CSV with an altitude_<unit> column)")


def read_file(path, format=None):
    """Read every profile in a file, and say which reader did.

    Parameters
    ----------
    path : str or Path
        Plain or gzip'd file.
    format : str, optional
        One of :data:`READERS`; detected from content when omitted.

    Returns
    -------
    format : str
    profiles : list of Profile
    """
    text = read_text(path)
    name = format or detect_format(text, path)
    return name, parse(name, text, path)


def read_profiles(path, format=None):
    """Every profile in a file (:func:`read_file` without the format name)."""
    return read_file(path, format)[1]


def parse(name, text, path):
    """Run reader ``name``; any failure of a reader on odd content is a WindFormatError."""
    try:
        return READERS[name](text, str(path))
    except WindFormatError:
        raise
    except (ValueError, IndexError, KeyError, TypeError, OverflowError) as e:
        raise WindFormatError(path, None, f"unreadable {name} content ({type(e).__name__}: {e})") from e
