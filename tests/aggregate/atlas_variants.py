"""Variants of scenarios/atlas_centaur_ascent.toml that tests fly (text edits of the TOML)."""
import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
EMBEDDED = ROOT / "wind_profiles" / "embedded"


def atlas_text(relief=None):
    """The scenario with its store made absolute (the copy lives elsewhere) and, with ``relief``,
    its eq 107 angle-of-attack load relief and that relief's schedule replaced by ``relief`` (a
    TOML fragment; "" for none): the vehicle before it was tuned to its winds lost control in a
    few percent of them."""
    text = (ROOT / "scenarios" / "atlas_centaur_ascent.toml").read_text()
    text = text.replace('store = "../wind_profiles/embedded"', f'store = "{EMBEDDED}"')
    if relief is not None:
        text = re.sub(r"\[condition\.autopilot\.load_relief\][^\n]*\nkind = \"angle_of_attack\"\nK_beta = [^\n]*\n",
                      relief, text, count=1)
        text = re.sub(r"# autopilot\.load_relief\.K_beta:[^\n]*\n\"autopilot\.load_relief\.K_beta\" = \[[^]]*\]\n", "",
                      text)
        assert "K_beta" not in text
    return text
