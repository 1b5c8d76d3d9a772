"""Sweep configurations: expansion, and rejection of bad ones before any run starts."""

from pathlib import Path

import pytest

import dem
from compare.cli import main
from compare.sweep import expand_config, load_config, run_key

BASE = {"delta_hat": 0.1, "friction": 0.05, "disk_radius": 5}
EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "sweep_fig2d.toml"


def test_cartesian_product_in_key_order_last_fastest():
    runs = expand_config({"sweep": {"phi": [2.0, 4.0], "seed": [0, 1, 2]}, "fixed": BASE})
    assert [(p.phi, p.seed) for p in runs] == [(2, 0), (2, 1), (2, 2), (4, 0), (4, 1), (4, 2)]
    assert all(isinstance(p, dem.Params) and p.disk_radius == 5 for p in runs)


def test_example_config_is_valid():
    runs = load_config(EXAMPLE)
    assert len(runs) == 18
    assert {p.disk_radius for p in runs} == {5, 13, 15}


@pytest.mark.parametrize("config, words", [
    ({"sweep": {"phi": [2.0], "frction": [0.1]}, "fixed": BASE}, ["frction", "friction"]),
    ({"sweep": {"phi": [2.0]}, "fixed": {**BASE, "colour": "red"}}, ["[fixed] colour"]),
    ({"sweep": {"phi": []}, "fixed": BASE}, ["[sweep] phi", "empty"]),
    ({"sweep": {"phi": 2.0}, "fixed": BASE}, ["[sweep] phi", "list"]),
    ({"sweep": {"phi": [2.0]}, "fixed": {**BASE, "seed": [1, 2]}}, ["[fixed] seed", "single"]),
    ({"sweep": {"phi": [2.0, 0.5]}, "fixed": BASE}, ["[sweep] phi = 0.5", ">= 1"]),
    ({"sweep": {"seed": [0, 1.5]}, "fixed": {**BASE, "phi": 2}}, ["seed", "integer"]),
    ({"sweep": {"solver": ["fista", "newton"]}, "fixed": {**BASE, "phi": 2}}, ["solver"]),
    ({"sweep": {"phi": [2.0], "beads": [91]}, "fixed": BASE}, ["disk_radius", "beads"]),
    ({"sweep": {"phi": [2.0]}, "fixed": {"delta_hat": 0.1, "friction": 0.1}},
     ["disk_radius", "beads"]),
    ({"sweep": {"phi": [2.0, 2]}, "fixed": BASE}, ["[sweep] phi", "twice"]),
    ({"sweep": {"phi": [2.0]}, "fixed": {**BASE, "phi": 3.0}}, ["phi", "both"]),
    ({"sweep": {"phi": [[2.0]]}, "fixed": BASE}, ["[sweep] phi", "number"]),
    ({"sweep": {"phi": [2.0]}, "fixed": BASE, "runs": {}}, ["runs"]),
    ({"fixed": BASE}, ["[sweep]"]),
    ({"sweep": {"phi": [True]}, "fixed": BASE}, ["[sweep] phi", "boolean"]),
    ({"sweep": {"disordered": [0, 1]}, "fixed": {**BASE, "phi": 2}}, ["disordered", "true"]),
])
def test_bad_config_is_rejected_naming_the_key(config, words):
    with pytest.raises(ValueError) as info:
        expand_config(config)
    for word in words:
        assert word in str(info.value)


def test_bad_value_anywhere_stops_everything_before_a_run(tmp_path):
    from compare.sweep import run_sweep

    def never(params, **kwargs):  # pragma: no cover - must not be called
        raise AssertionError("a run started")

    config = {"sweep": {"phi": [2.0, 4.0, -1.0]}, "fixed": BASE}
    with pytest.raises(ValueError, match="phi = -1.0"):
        run_sweep(config, tmp_path / "out", workers=1, run_fn=never)
    assert not (tmp_path / "out").exists()


def test_cli_bad_config_is_one_line_exit_2(tmp_path, capsys):
    cfg = tmp_path / "bad.toml"
    cfg.write_text('[sweep]\nphi = [2.0]\nfriction = [0.05]\n[fixed]\ndelta_hat = 0.1\n'
                   'disk_radius = 5\nsolvr = "fista"\n')
    assert main(["sweep", str(cfg), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("error:") and "solvr" in err[0]
    assert "bad.toml" in err[0]
    assert not (tmp_path / "o").exists()


def test_cli_invalid_toml_and_missing_file(tmp_path, capsys):
    cfg = tmp_path / "broken.toml"
    cfg.write_text("[sweep\nphi = 1\n")
    assert main(["sweep", str(cfg)]) == 2
    assert "not valid TOML" in capsys.readouterr().err
    assert main(["sweep", str(tmp_path / "none.toml")]) == 2


def test_run_key_is_stable_and_spelling_independent():
    a = dem.Params(phi=2, delta_hat=0.1, friction=0.05, disk_radius=5)
    b = dem.Params(phi=2.0, delta_hat=0.1, friction=0.05, disk_radius=5.0)
    assert run_key(a) == run_key(b) == run_key(a.to_dict())
    assert len(run_key(a)) == 12 and int(run_key(a), 16) >= 0
    assert run_key(a.replace(seed=1)) != run_key(a)
    assert run_key(a) == run_key(dict(reversed(list(a.to_dict().items()))))  # key order


@pytest.mark.parametrize("workers", [0, -1, 1.5, "two", True])
def test_bad_worker_count_is_rejected(tmp_path, workers):
    from compare.sweep import run_sweep

    with pytest.raises(ValueError, match="workers"):
        run_sweep({"sweep": {"phi": [2.0]}, "fixed": BASE}, tmp_path / "o", workers=workers)
