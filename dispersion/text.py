"""Text from input files made safe to show on a terminal, in a Markdown or a CSV table.

A station name, a file name or a scenario string is whatever its author wrote: an ANSI escape
sequence in it would recolour, move or clear the terminal that prints it, a bidirectional
override would show other text than is there, a ``|`` or ``<`` would break out of a Markdown
table, and a leading ``=`` would make a spreadsheet run a formula. These functions are applied
where such text reaches its reader (the HTML report escapes its own).
"""

import unicodedata

#: the first characters that make a spreadsheet read a CSV cell as a formula (OWASP, "CSV injection")
FORMULA_START = ("=", "+", "-", "@", "\t", "\r")

#: characters by which a Markdown cell's text could end its cell or become HTML, a link or code,
#: escaped with a backslash (emphasis marks are left: ``max_q_alpha`` stays readable as text)
MARKDOWN_SPECIAL = set("\\`[]<>|")


def printable(text):
    """``text`` with every character that is not printable (controls, escape sequences' ESC,
    line breaks, bidirectional and zero-width format characters) written as its Python escape.

    Parameters
    ----------
    text : str

    Returns
    -------
    str
        One line, shown as it is stored.

    Examples
    --------
    >>> printable("KSC\\x1b[2J\\u202e")
    'KSC\\\\x1b[2J\\\\u202e'
    >>> printable("Perth Airport")
    'Perth Airport'
    """
    text = str(text)
    if text.isprintable():
        return text
    return "".join(c if _shown(c) else c.encode("unicode_escape").decode("ascii") for c in text)


def _shown(c):
    """Printable, or a space (no-break and narrow spaces are not ``isprintable`` but are harmless)."""
    return c.isprintable() or unicodedata.category(c) == "Zs"


def markdown_cell(text):
    """``text`` as a Markdown table cell or list item: :func:`printable`, with the characters
    of :data:`MARKDOWN_SPECIAL` escaped so that it is shown as written.

    Examples
    --------
    >>> markdown_cell("a|b <script>")
    'a\\\\|b \\\\<script\\\\>'
    """
    return "".join("\\" + c if c in MARKDOWN_SPECIAL else c for c in printable(text))


def csv_cell(value):
    """A CSV cell that a spreadsheet shows as text: a string starting with one of
    :data:`FORMULA_START` (and not a number) gets a leading apostrophe; other values pass.

    Examples
    --------
    >>> csv_cell("=HYPERLINK(1)"), csv_cell("-1.5"), csv_cell(2.0)
    ("'=HYPERLINK(1)", '-1.5', 2.0)
    """
    if not isinstance(value, str) or len(value) < 2 or not value.startswith(FORMULA_START):
        return value
    try:
        float(value)
        return value
    except ValueError:
        return "'" + value


def unprintable_in(doc):
    r"""Where a parsed document (nested dicts and lists, as from TOML) holds a key or a string with
    a character that :func:`printable` would escape; line breaks and tabs are allowed in strings.

    Returns
    -------
    (str, str) or None
        The dotted key path and the character's escape, e.g. ``("scenario.name", "\x1b")``.

    Examples
    --------
    >>> unprintable_in({"scenario": {"name": "ok", "stations": [{"name": "a\x1b[2J"}]}})
    ('scenario.stations[0].name', '\\x1b')
    >>> unprintable_in({"description": "two\nlines"}) is None
    True
    """
    stack = [("", doc)]
    while stack:                    # no recursion: a document may nest as deeply as its parser allows
        where, node = stack.pop()
        if isinstance(node, dict):
            for key, value in node.items():
                bad = next((c for c in str(key) if not _shown(c)), None)
                if bad is not None:
                    return f"{where}.{printable(key)}".lstrip("."), printable(bad)
                stack.append((f"{where}.{key}".lstrip("."), value))
        elif isinstance(node, list):
            stack.extend((f"{where}[{k}]", v) for k, v in reversed(list(enumerate(node))))
        elif isinstance(node, str):
            bad = next((c for c in node if not _shown(c) and c not in "\n\t"), None)
            if bad is not None:
                return where, printable(bad)
    return None
