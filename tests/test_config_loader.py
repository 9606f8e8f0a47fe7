"""The one config loader (twinsat_gym.configfile): every kind of file rejects an unknown key with a
message naming the key and the file, and every shipped file under configs/ loads."""

from __future__ import annotations

import importlib
import shutil

import pytest
import yaml

from twinsat_gym import configfile, resources
from twinsat_gym.configfile import Key, Schema

PAPER_KEYS = {"fig2": "response_plots.RESPONSE_KEYS", "fig3": "response_plots.RESPONSE_KEYS",
              "fig4": "response_plots.RESPONSE_KEYS", "fig5": "response_plots.RESPONSE_KEYS", "fig6": "fig6.KEYS",
              "fig7": "fig7.KEYS", "stability_maps": "stability_maps.KEYS", "table1": "table1.KEYS",
              "elliptic": "elliptic.KEYS", "stiffness": "stiffness.KEYS", "three_axis": "three_axis.KEYS"}


def _keys(spec):
    mod, attr = spec.split(".")
    return getattr(importlib.import_module(f"twinsat_gym.reproduction.{mod}"), attr)


# --------------------------------------------------------------------------- the loader itself
SCHEMA = Schema("test", {"n": Key(int, required=True, lo=1), "x": Key(float, default=2.0, lo=0.0, lo_open=True),
                         "mode": Key(str, choices=("a", "b")),
                         "sub": Key(Schema("sub", {"y": Key(bool)}), default={})})


def test_check_fills_defaults_and_converts():
    assert configfile.check({"n": 3}, SCHEMA) == {"n": 3, "x": 2.0, "sub": {}}
    assert configfile.check({"n": 3, "x": 1, "sub": {"y": True}}, SCHEMA)["x"] == 1.0


@pytest.mark.parametrize("doc, match", [
    ({"n": 1, "colour": 1}, r"f\.yaml: unknown key 'colour' in a test config; allowed keys are"),
    ({"n": 1, "sub": {"z": 1}}, r"f\.yaml: unknown key 'z' under 'sub'"),
    ({}, r"f\.yaml: missing required key\(s\) \['n'\]"),
    ({"n": 0}, r"f\.yaml: n=0 must be an integer in \[1, inf\)"),
    ({"n": True}, r"f\.yaml: n=True must be an integer"),
    ({"n": 1.5}, r"f\.yaml: n=1.5 must be an integer"),
    ({"n": 1, "x": 0.0}, r"f\.yaml: x=0.0 is outside the allowed range \(0, inf\)"),
    ({"n": 1, "x": "1e4"}, r"f\.yaml: x='1e4' must be a number"),
    ({"n": 1, "mode": "c"}, r"f\.yaml: mode='c' is not one of \('a', 'b'\)"),
    ({"n": 1, "sub": {"y": 1}}, r"f\.yaml: sub\.y=1 must be true or false"),
    ({"n": 1, "sub": [1]}, r"f\.yaml: sub must be a mapping"),
    ([1, 2], r"f\.yaml: the document must be a mapping"),
    (None, r"f\.yaml: the document must be a mapping .*empty document"),
])
def test_check_errors_name_file_key_and_value(doc, match):
    with pytest.raises(ValueError, match=match):
        configfile.check(doc, SCHEMA, "f.yaml")


def test_read_yaml_errors_name_the_file(tmp_path):
    p = tmp_path / "bad.yaml"
    p.write_text("a: [1, 2\n")
    with pytest.raises(ValueError, match=r"bad\.yaml: not valid YAML"):
        configfile.load(p, SCHEMA)
    with pytest.raises(ValueError, match=r"missing\.yaml.* cannot be read: no such file"):
        configfile.load(tmp_path / "missing.yaml", SCHEMA)
    p.write_text("n: !!float 1e5\n")  # rl-zoo's tag: safe_load reads a float, the int key refuses it
    with pytest.raises(ValueError, match="n=100000.0 must be an integer"):
        configfile.load(p, SCHEMA)
    p.write_text("!!python/object:os.system ls\n")  # safe_load: never constructs Python objects
    with pytest.raises(ValueError, match="not valid YAML"):
        configfile.load(p, SCHEMA)


# --------------------------------------------------------------------------- every shipped file loads
def test_every_shipped_config_loads():
    from agents.config import load_config as load_ppo
    from agents.zoo import ALGOS, load_zoo_hyperparams
    from twinsat_gym.envs.scenarios import SCENARIOS, load_scenario
    from twinsat_gym.reproduction import configs, outputs
    from twinsat_gym.sweep import load_config as load_sweep

    seen = set()
    for p in resources.config_dir("env").glob("*.yaml"):
        assert load_scenario(p) == SCENARIOS[p.stem]
        seen.add(p)
    ctx = outputs.Context(command="test")
    for p in resources.config_dir("paper").glob("*.yaml"):
        for quick in (False, True):
            assert configs.load_config(p.stem, quick, ctx, required=_keys(PAPER_KEYS[p.stem]))["_path"] == str(p)
        seen.add(p)
    for p in resources.config_dir("ppo").glob("*.yaml"):
        assert load_ppo(p)["n_envs"] >= 1
        seen.add(p)
    for p in resources.config_dir("sweeps").glob("*.yaml"):
        assert load_sweep(p).task
        seen.add(p)
    for algo in ALGOS:
        assert load_zoo_hyperparams(algo)["n_timesteps"] >= 1
        seen.add(resources.config_dir("rl-zoo") / f"{algo}.yml")
    for p in resources.config_dir("rl-zoo").glob("*-*.yml"):  # a design's own file, <algo>-<design>.yml
        assert p.stem.split("-")[0] in ALGOS and load_zoo_hyperparams(p.stem.split("-")[0], p)["n_timesteps"] >= 1
        seen.add(p)
    every = {p for p in resources.config_dir().rglob("*") if p.suffix in (".yaml", ".yml")}
    assert every == seen


# --------------------------------------------------------------------------- every kind rejects an unknown key
def _with_unknown_key(src, dst, under=None):
    d = yaml.safe_load(src.read_text())
    (d if under is None else d[under])["colour"] = "red"
    dst.write_text(yaml.safe_dump(d, sort_keys=False))
    return dst


def test_scenario_file_rejects_unknown_key(tmp_path):
    from twinsat_gym.envs.scenarios import get_scenario, load_scenario

    for name in ("nominal", "nominal-dr"):
        p = _with_unknown_key(resources.config_file("env", f"{name}.yaml"), tmp_path / f"{name}.yaml")
        with pytest.raises(ValueError, match=rf"{name}\.yaml: unknown key 'colour' in a scenario config"):
            load_scenario(p)
        with pytest.raises(ValueError, match=rf"{name}\.yaml: unknown key 'colour'"):
            get_scenario(str(p))
    d = yaml.safe_load(resources.config_file("env", "nominal-dr.yaml").read_text())
    d["randomize"]["C"]["width"] = 1
    (tmp_path / "x.yaml").write_text(yaml.safe_dump(d))
    with pytest.raises(ValueError, match=r"x\.yaml: unknown key 'width' under 'randomize\.C'"):
        load_scenario(tmp_path / "x.yaml")
    d["randomize"] = {"eccentricity": {"low": 0, "high": 1}}
    (tmp_path / "x.yaml").write_text(yaml.safe_dump(d))
    with pytest.raises(ValueError, match=r"x\.yaml: unknown key 'eccentricity' under 'randomize'"):
        load_scenario(tmp_path / "x.yaml")
    d = yaml.safe_load(resources.config_file("env", "nominal.yaml").read_text())
    d["params"]["Ir1"] = 2.0  # domain validation (SystemParams) stays with the scenario, naming the file
    (tmp_path / "x.yaml").write_text(yaml.safe_dump(d))
    with pytest.raises(ValueError, match=r"x\.yaml: params: Ir1=2.0 is outside the allowed range"):
        load_scenario(tmp_path / "x.yaml")


def test_paper_config_rejects_unknown_key(tmp_path):
    from twinsat_gym.reproduction import configs, outputs

    d = tmp_path / "paper"
    shutil.copytree(resources.config_dir("paper"), d)
    _with_unknown_key(d / "fig6.yaml", d / "fig6.yaml")
    with pytest.raises(ValueError, match=r"fig6\.yaml: unknown key 'colour' in a paper figure config"):
        configs.load_config("fig6", False, outputs.Context(command="t", config_dir=d),
                            required=_keys(PAPER_KEYS["fig6"]))


def test_ppo_config_rejects_unknown_key(tmp_path):
    from agents.config import load_config

    p = _with_unknown_key(resources.config_file("ppo", "nominal.yaml"), tmp_path / "ppo.yaml", under="TwinSat-v0")
    with pytest.raises(ValueError, match=r"ppo\.yaml: unknown key 'colour' under 'TwinSat-v0'"):
        load_config(p)


def test_zoo_file_rejects_unknown_key(tmp_path):
    from agents.zoo import load_zoo_hyperparams

    p = _with_unknown_key(resources.config_dir("rl-zoo") / "sac.yml", tmp_path / "sac.yml", under="TwinSat-v0")
    with pytest.raises(ValueError, match=r"sac\.yml: unknown key 'colour' under 'TwinSat-v0'"):
        load_zoo_hyperparams("sac", p)


def test_sweep_file_rejects_unknown_key(tmp_path):
    from twinsat_gym.sweep import load_config

    p = _with_unknown_key(resources.config_file("sweeps", "tiny.yaml"), tmp_path / "tiny.yaml")
    with pytest.raises(ValueError, match=r"tiny\.yaml: unknown key 'colour' in a sweep config"):
        load_config(p)
    p.write_text("task: echo\ndesign: {axes: {x: [1]}}\nseed: -1\n")
    with pytest.raises(ValueError, match=r"tiny\.yaml: seed=-1 must be an integer in \[0, "):
        load_config(p)


def test_physics_config_rejects_unknown_key(tmp_path):
    from twinsat_gym.commands.params_args import load_yaml

    p = tmp_path / "case.yaml"
    p.write_text("params: {C: 5000.0}\nsimulte: {orbits: 1}\n")
    with pytest.raises(ValueError, match=r"case\.yaml: unknown key 'simulte' in a physics config"):
        load_yaml(p)
    p.write_text("")
    assert load_yaml(p) == {}
