"""Scenario registry: paper Tables 3 and 4, calm, user TOML files and their errors."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import pytest

from channels.errors import ScenarioError
from channels.scenarios import Scenario, all_scenarios, get_scenario, list_scenarios, load_scenario_file


@pytest.mark.parametrize("tenths", range(4, 11))
def test_table3_ebb_and_flood(tenths: int) -> None:
    ebb, flood = get_scenario(f"E{tenths:02d}"), get_scenario(f"F{tenths:02d}")
    assert (ebb.tide, ebb.current_speed_kn, ebb.wind_speed_kn, ebb.wind_from_deg) == ("ebb", tenths / 10, 20.0, 0.0)
    assert (flood.tide, flood.current_speed_kn, flood.wind_speed_kn, flood.wind_from_deg) == (
        "flood",
        tenths / 10,
        20.0,
        270.0,
    )
    assert ebb.source == flood.source == "paper Table 3"
    assert ebb.current_scale == flood.current_scale == 1.0


def test_table4_wind_changes_from_e08() -> None:
    e08 = get_scenario("E08")
    expected = {"E08WM20-": (16.0, 0.0), "E08WM20+": (24.0, 0.0), "E08WD250": (20.0, 250.0), "E08WD290": (20.0, 290.0)}
    for name, (wind_kn, wind_from) in expected.items():
        variant = get_scenario(name)
        assert variant.wind_speed_kn == pytest.approx(wind_kn) and variant.wind_from_deg == wind_from
        assert (variant.tide, variant.current_speed_kn) == (e08.tide, e08.current_speed_kn)
        assert variant.source == "paper Table 4"


def test_calm_and_listing_order() -> None:
    calm = get_scenario("calm")
    assert (calm.tide, calm.current_speed_kn, calm.wind_speed_kn) == ("none", 0.0, 0.0)
    names = list_scenarios()
    assert names[:7] == [f"E{t:02d}" for t in range(4, 11)]
    assert names[7:14] == [f"F{t:02d}" for t in range(4, 11)]
    assert names[14:] == ["E08WM20-", "E08WM20+", "E08WD250", "E08WD290", "calm"]
    assert [s.name for s in all_scenarios()] == names


def test_unknown_name_lists_the_known_ones() -> None:
    with pytest.raises(ScenarioError) as raised:
        get_scenario("E11")
    message = str(raised.value)
    assert "'E11'" in message and "E04" in message and "F10" in message and "E08WD290" in message and "calm" in message


def test_scenario_is_frozen_and_scales() -> None:
    scenario = dataclasses.replace(get_scenario("F08"), current_scale=1.2)
    assert scenario.effective_current_speed_kn == pytest.approx(0.96)
    with pytest.raises(dataclasses.FrozenInstanceError):
        scenario.wind_speed_kn = 3.0  # type: ignore[misc]
    assert scenario.to_dict()["current_scale"] == 1.2


USER_FILE = """
[[scenario]]
name = "E08-strong"
tide = "ebb"
current_speed_kn = 0.8
current_scale = 1.2
wind_speed_kn = 25
wind_from_deg = 10.0
description = "stronger"

[[scenario]]
name = "flood-only"
tide = "flood"
current_speed_kn = 1.0
wind_speed_kn = 0.0
wind_from_deg = 0.0
"""


def test_user_file_with_several_scenarios(tmp_path: Path) -> None:
    path = tmp_path / "mine.toml"
    path.write_text(USER_FILE)
    found = load_scenario_file(path)
    assert [s.name for s in found] == ["E08-strong", "flood-only"]
    strong = found[0]
    assert strong.wind_speed_kn == 25.0 and isinstance(strong.wind_speed_kn, float)
    assert strong.effective_current_speed_kn == pytest.approx(0.96)
    assert found[1].source == str(path) and found[1].current_scale == 1.0
    assert get_scenario("flood-only", file=path) == found[1]
    assert get_scenario("E04", file=path) == get_scenario("E04")
    assert list_scenarios(path)[-2:] == ["E08-strong", "flood-only"]
    with pytest.raises(ScenarioError, match="holds 2 scenarios"):
        get_scenario(path)


def test_user_file_with_one_scenario_by_path(tmp_path: Path) -> None:
    path = tmp_path / "one.toml"
    path.write_text(USER_FILE.split("[[scenario]]")[0] + "[[scenario]]" + USER_FILE.split("[[scenario]]")[1])
    assert get_scenario(str(path)).name == "E08-strong"


BASE = {"name": "x", "tide": "ebb", "current_speed_kn": 0.5, "wind_speed_kn": 20.0, "wind_from_deg": 0.0}


@pytest.mark.parametrize(
    ("change", "field_name"),
    [
        ({"current_speed_kn": -0.1}, "current_speed_kn"),
        ({"wind_speed_kn": -5.0}, "wind_speed_kn"),
        ({"current_scale": -1.0}, "current_scale"),
        ({"tide": "spring"}, "tide"),
        ({"wind_from_deg": 360.0}, "wind_from_deg"),
        ({"wind_from_deg": "N"}, "wind_from_deg"),
        ({"current_speed_kn": "fast"}, "current_speed_kn"),
        ({"tide": "none"}, "current_speed_kn"),
        ({"gust_kn": 3.0}, "gust_kn"),
        ({"name": "E08"}, "name"),
    ],
)
def test_bad_user_scenario_names_the_field(tmp_path: Path, change: dict[str, object], field_name: str) -> None:
    entry = {**BASE, **change}
    lines = ["[[scenario]]"] + [f"{k} = {v!r}".replace("'", '"') for k, v in entry.items()]
    path = tmp_path / "bad.toml"
    path.write_text("\n".join(lines) + "\n")
    with pytest.raises(ScenarioError) as raised:
        load_scenario_file(path)
    message = str(raised.value)
    assert str(path) in message and f"{field_name}:" in message, message


def test_bad_scenario_files(tmp_path: Path) -> None:
    path = tmp_path / "s.toml"
    path.write_text('[[scenario]]\nname = "y"\ntide = "ebb"\n')
    with pytest.raises(ScenarioError, match="current_speed_kn: missing"):
        load_scenario_file(path)
    path.write_text('title = "oops"\n')
    with pytest.raises(ScenarioError, match="title: unknown key"):
        load_scenario_file(path)
    path.write_text("[[scenario]\n")
    with pytest.raises(ScenarioError, match="not valid TOML"):
        load_scenario_file(path)
    calm_entry = '[[scenario]]\nname = "a"\ntide = "none"\ncurrent_speed_kn = 0\nwind_speed_kn = 0\nwind_from_deg = 0\n'
    path.write_text(calm_entry + calm_entry)
    with pytest.raises(ScenarioError, match="appears twice"):
        load_scenario_file(path)
    with pytest.raises(ScenarioError, match="no such scenario file"):
        load_scenario_file(tmp_path / "absent.toml")


def test_direct_construction_validates() -> None:
    with pytest.raises(ScenarioError, match="tide"):
        Scenario(name="z", tide="neap", current_speed_kn=0.0, wind_speed_kn=0.0, wind_from_deg=0.0)
