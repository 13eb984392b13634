"""The simulate configuration: keys, defaults, ranges, derived quantities, overrides."""

from __future__ import annotations

import copy
import math
from pathlib import Path

import pytest
import yaml

from millacoustic.config import (
    apply_overrides,
    critical_speed_rpm,
    from_dict,
    load_config,
    load_config_text,
    slice_scale,
)
from millacoustic.errors import ConfigError

PAPER = Path(__file__).resolve().parents[1] / "configs" / "hosseini2011.yaml"


@pytest.fixture
def paper() -> dict:
    return yaml.safe_load(PAPER.read_text())


def test_paper_config_loads_with_the_papers_values():
    cfg = load_config(PAPER)
    assert cfg.mill.diameter_m == 1.524
    assert cfg.mill.lifters.count == 12
    assert cfg.contact.normal_stiffness_n_m == 10_000
    assert cfg.contact.tangential_stiffness_n_m == 20_000
    assert cfg.speed_rpm == 24
    # the paper: 24 rpm is "70 % of critical"; with N_c = 42.3 / sqrt(D - d) it is 68.9 %
    assert cfg.fraction_critical == pytest.approx(0.689, abs=0.001)
    assert cfg.text == PAPER.read_text()


def test_critical_speed_convention_is_42_3_over_sqrt_d_minus_d():
    # N_c = 42.3 / sqrt(D - d) at g = 9.81 (to the 3 digits of the textbook constant)
    for D, d in [(1.524, 0.0506), (5.0, 0.1), (0.3, 0.02)]:
        assert critical_speed_rpm(D, d) == pytest.approx(42.3 / math.sqrt(D - d), rel=2e-3)
    # and exactly from omega^2 (D - d) / 2 = g
    w = critical_speed_rpm(1.524, 0.0506) * 2 * math.pi / 60
    assert w**2 * (1.524 - 0.0506) / 2 == pytest.approx(9.81, rel=1e-12)


def test_speed_fraction_critical_gives_the_rpm(paper):
    del paper["mill"]["speed_rpm"]
    paper["mill"]["speed_fraction_critical"] = 0.7
    cfg = from_dict(paper)
    assert cfg.speed_rpm == pytest.approx(0.7 * critical_speed_rpm(1.524, 0.0506))


def test_ball_counts_from_filling():
    cfg3 = load_config(PAPER, ["simulation.dimensions=3"])
    # 0.30 * pi 0.762^2 * 0.3048 * (1 - 0.4) / (pi/6 * 0.0506^3)
    v_ball = math.pi / 6 * 0.0506**3
    expect3 = 0.30 * math.pi * 0.762**2 * 0.3048 * 0.6 / v_ball
    assert cfg3.ball_count == round(expect3)
    assert 1400 <= cfg3.ball_count <= 1500
    cfg2 = load_config(PAPER)
    expect2 = 0.30 * math.pi * 0.762**2 * 0.82 / (math.pi * 0.0253**2)
    assert cfg2.ball_count == round(expect2)
    # the 2D slice stands for the whole length with the 3D charge's mass
    s = slice_scale(cfg2, cfg2.ball_count, v_ball)
    assert s * cfg2.ball_count == pytest.approx(expect3, rel=1e-9)


@pytest.mark.parametrize(
    ("section", "key", "value", "needle"),
    [
        ("contact", "normal_stiffness_n_m", -3, "allowed (0, 1e+12]"),
        ("contact", "friction", -0.1, "contact.friction = -0.1"),
        ("charge", "filling", 0.9, "charge.filling = 0.9 is out of range"),
        ("simulation", "dimensions", 4, "allowed values: [2, 3]"),
        ("simulation", "dt_s", "fast", "expected a number or 'auto'"),
        ("contact", "clamp_normal_force", "yes", "expected true or false"),
        ("output", "shell_bins", 2.5, "expected an integer"),
    ],
)
def test_out_of_range_values_name_key_value_and_range(paper, section, key, value, needle):
    paper[section][key] = value
    with pytest.raises(ConfigError) as exc:
        from_dict(paper, source="my.yaml")
    msg = str(exc.value)
    assert msg.startswith("my.yaml: ")
    assert needle in msg


def test_unknown_key_suggests_the_nearest(paper):
    paper["contact"]["normal_stifness_n_m"] = 1.0
    with pytest.raises(ConfigError, match="did you mean 'normal_stiffness_n_m'"):
        from_dict(paper)
    bad = copy.deepcopy(paper)
    bad["simulaton"] = {}
    with pytest.raises(ConfigError, match="unknown section 'simulaton'; did you mean 'simulation'"):
        from_dict(bad)


def test_exactly_one_speed_and_one_charge_placement(paper):
    both = copy.deepcopy(paper)
    both["mill"]["speed_fraction_critical"] = 0.7
    with pytest.raises(ConfigError, match="exactly one of 'mill.speed_rpm'"):
        from_dict(both)
    neither = copy.deepcopy(paper)
    del neither["mill"]["speed_rpm"]
    with pytest.raises(ConfigError, match="exactly one of 'mill.speed_rpm'"):
        from_dict(neither)
    two = copy.deepcopy(paper)
    two["charge"]["count"] = 10
    with pytest.raises(ConfigError, match="exactly one of 'charge.filling'"):
        from_dict(two)


def test_missing_required_key(paper):
    del paper["contact"]["friction"]
    with pytest.raises(ConfigError, match="required key 'contact.friction' is missing"):
        from_dict(paper)


def test_lifters_taller_than_the_room_left_are_refused(paper):
    paper["mill"]["lifters"]["height_m"] = 0.75
    with pytest.raises(ConfigError, match="mill.lifters.height_m = 0.75 leaves no room"):
        from_dict(paper)


def test_positions_must_match_dimensions(paper):
    del paper["charge"]["filling"]
    paper["charge"]["positions_m"] = [[0.0, -0.5, 0.1]]
    with pytest.raises(ConfigError, match=r"positions_m\[0\].*2 finite coordinates"):
        from_dict(paper)
    paper["charge"]["positions_m"] = [[0.0, -0.5], [0.1, -0.5]]
    cfg = from_dict(paper)
    assert cfg.ball_count == 2


def test_overrides_replace_values_and_exclusive_partners(paper):
    data = apply_overrides(
        copy.deepcopy(paper),
        ["mill.speed_fraction_critical=0.8", "charge.count=50", "output.shell_bins=36"],
    )
    cfg = from_dict(data)
    assert cfg.mill.speed_rpm is None
    assert cfg.fraction_critical == pytest.approx(0.8)
    assert cfg.ball_count == 50
    assert cfg.output.shell_bins == 36


@pytest.mark.parametrize("item", ["mill.speed_rpm", "speed_rpm=3", "mill.speed_rpm=[1,"])
def test_malformed_overrides(item):
    with pytest.raises(ConfigError, match="--set"):
        apply_overrides({}, [item])


def test_override_text_round_trips_to_the_same_config():
    cfg = load_config(PAPER, ["mill.speed_rpm=20", "simulation.seed=7"])
    again = load_config_text(cfg.text)
    assert again.speed_rpm == 20
    assert again.simulation.seed == 7
    assert again.contact == cfg.contact


def test_yaml_number_without_exponent_sign_is_a_number(paper):
    paper["materials"] = {"ball_youngs_modulus_pa": "12.0e9"}
    assert from_dict(paper).materials.ball_youngs_modulus_pa == 12e9


def test_unreadable_and_empty_files(tmp_path):
    with pytest.raises(ConfigError, match="cannot read"):
        load_config(tmp_path / "nope.yaml")
    empty = tmp_path / "empty.yaml"
    empty.write_text("")
    with pytest.raises(ConfigError, match="empty"):
        load_config(empty)
    broken = tmp_path / "broken.yaml"
    broken.write_text("mill: [1, 2\n")
    with pytest.raises(ConfigError, match="not valid YAML"):
        load_config(broken)


def test_config_is_frozen():
    cfg = load_config(PAPER)
    with pytest.raises(AttributeError):
        cfg.mill.diameter_m = 2.0  # type: ignore[misc]


# ------------------------------------------------------------------ one declaration per key
DOCS_SCHEMA = Path(__file__).resolve().parents[1] / "docs" / "schema.md"


def test_docs_schema_config_table_is_the_generated_one():
    from millacoustic.config import with_config_table

    text = DOCS_SCHEMA.read_text()
    assert with_config_table(text) == text, (
        "docs/schema.md's configuration table differs from millacoustic/config.py; "
        "regenerate it: python -m millacoustic.config docs/schema.md"
    )


def test_the_table_and_the_keys_listing_carry_each_declaration():
    from millacoustic.config import KEYS, config_table, keys_text

    table, listing = config_table(), keys_text()
    assert "| `mill.lifters.height_m` | 0.05 | m | (0, 10] | radial height |" in table
    assert "| `contact.model` | linear |  | linear, hertz_mindlin | contact model |" in table
    assert "| `charge.ball_diameter_m` | required | m | (0, 1] |" in table
    assert "| `output.load_rate_hz` | auto | Hz | (0, 1e+07] or auto |" in table
    for name in KEYS:
        assert f"`{name}`" in table and name in listing


def test_a_section_field_without_a_key_declaration_is_refused():
    import dataclasses

    from millacoustic.config import _keys, key

    @dataclasses.dataclass(frozen=True, kw_only=True)
    class Section:
        declared: float = key(float, 1.0, 0.0, 2.0)
        undeclared: float = 3.0

    with pytest.raises(TypeError, match=r"Section.undeclared: declare configuration keys"):
        _keys(Section)


def test_missing_keys_take_the_dataclass_defaults(paper):
    from millacoustic.config import Contact, Lifters, Materials, Microphones, Output

    for sec in ("output", "microphones", "materials"):
        paper.pop(sec, None)
    paper["contact"] = {k: v for k, v in paper["contact"].items() if k != "clamp_normal_force"}
    paper["mill"]["lifters"] = {"count": 12}
    cfg = from_dict(paper)
    assert cfg.output == Output() and cfg.output.shell_bins == 72
    assert cfg.microphones == Microphones() and cfg.microphones.theta_deg == (7.5,)
    assert cfg.materials == Materials()
    assert cfg.mill.lifters == Lifters(count=12)
    assert cfg.contact.clamp_normal_force is Contact.clamp_normal_force is True


#: the unit of each name suffix (docs/schema.md: the unit in every name's suffix)
SUFFIX_UNITS = {
    "_m": "m",
    "_s": "s",
    "_deg": "deg",
    "_rpm": "rpm",
    "_hz": "Hz",
    "_pa": "Pa",
    "_n_m": "N/m",
    "_m_s": "m/s",
    "_m_s2": "m/s^2",
    "_kg_m3": "kg/m^3",
}


def test_each_keys_unit_is_the_one_its_name_says():
    from millacoustic.config import KEYS

    for name, k in KEYS.items():
        suffix = max((s for s in SUFFIX_UNITS if name.endswith(s)), key=len, default=None)
        want = SUFFIX_UNITS[suffix] if suffix else ""
        assert k.unit == want, f"{name}: unit {k.unit!r}, its name says {want!r}"
        assert k.help, f"{name}: no meaning declared"


def test_default_of_a_key():
    from millacoustic.config import default

    assert default("output.shell_bins") == 72
    assert default("mill.lifters.angle_deg") == 90.0
    with pytest.raises(ConfigError, match="did you mean 'output.shell_bins'"):
        default("output.shell_bin")
    with pytest.raises(ConfigError, match="required"):
        default("mill.diameter_m")


def test_the_dem_scenes_defaults_are_the_configurations():
    import dataclasses

    from millacoustic.config import default
    from millacoustic.dem.engine import Scene

    d = {f.name: f.default for f in dataclasses.fields(Scene)}
    lifters = ("count", "height_m", "thickness_m", "angle_deg", "offset_deg")
    assert d["lifters"] == tuple(default(f"mill.lifters.{k}") for k in lifters)
    assert d["n_bins"] == default("output.shell_bins")
    assert d["model"] == default("contact.model")
    assert d["mu_roll"] == default("contact.rolling_friction")


def test_simulate_keys_prints_every_key_without_a_config():
    from click.testing import CliRunner

    from millacoustic.cli import main
    from millacoustic.config import KEYS

    r = CliRunner().invoke(main, ["simulate", "--keys"])
    assert r.exit_code == 0, r.output
    lines = r.output.splitlines()
    assert len(lines) == 1 + len(KEYS)
    assert lines[1].split()[:4] == ["mill.diameter_m", "required", "m", "[0.05,"]
    assert any(ln.split()[:3] == ["output.shell_bins", "72", "[1,"] for ln in lines)
