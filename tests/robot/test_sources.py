"""Every robot figure is sourced, estimated with a range, or a setting, and the docs say the same."""

import dataclasses
from pathlib import Path

from nxtsim.robot.sources import ESTIMATED, SETTINGS, SOURCED, estimated_fields
from nxtsim.robot.spec import FIELD_RANGES, RobotSpec

PHYSICS = (Path(__file__).resolve().parents[2] / "docs" / "physics.md").read_text(encoding="utf-8")


def _section(title: str) -> str:
    return PHYSICS.split(f"### {title}", 1)[1].split("\n#", 1)[0]


def test_every_field_is_in_exactly_one_list():
    names = [f.name for f in dataclasses.fields(RobotSpec)]
    for name in names:
        kinds = [k for k, table in (("sourced", SOURCED), ("estimated", ESTIMATED),
                                    ("setting", SETTINGS)) if name in table]  # fmt: skip
        assert len(kinds) == 1, (name, kinds)
    assert set(SOURCED) | set(ESTIMATED) | set(SETTINGS) == set(names)


def test_each_estimate_holds_its_default_and_fits_the_allowed_range():
    default = RobotSpec()
    for name, est in ESTIMATED.items():
        value = getattr(default, name)
        assert est.low < est.high and est.low <= value <= est.high, name
        allowed = FIELD_RANGES[name]
        assert allowed.low <= est.low and est.high <= allowed.high, name
    # the robot is valid at every corner that matters: all estimates low, all high
    for pick in (0, 1):
        RobotSpec().replace(**{n: type(getattr(default, n))(ESTIMATED[n][pick])
                               for n in ESTIMATED})  # fmt: skip


def test_pinned_fields_are_not_varied():
    assert "touch_force_n" in estimated_fields()
    assert "touch_force_n" not in estimated_fields({"touch_force_n"})


def test_physics_md_tables_say_the_same():
    sections = {t: _section(t) for t in ("Sourced", "Estimated", "Settings")}
    first_cells = {t: " ".join(x.split("|")[1] for x in text.splitlines() if x.startswith("| `"))
                   for t, text in sections.items()}  # fmt: skip
    for title, table in (("Sourced", SOURCED), ("Estimated", ESTIMATED), ("Settings", SETTINGS)):
        for name in table:
            where = [t for t, cells in first_cells.items() if f"`{name}`" in cells]
            assert where == [title], (name, where)
    for name, est in ESTIMATED.items():
        row = next(x for x in sections["Estimated"].splitlines() if x.startswith(f"| `{name}` |"))
        assert f"| {est.low:g} to {est.high:g} |" in row, (name, row)
        assert float(row.split("|")[2]) == getattr(RobotSpec(), name), (name, row)
