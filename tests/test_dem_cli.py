"""``crackscale simulate``: exit status 2 with one line for bad input, JSON keys, --out."""

import json
import subprocess
import sys

import pytest

import dem
from compare.cli import main

KEYS = {"M", "bonds_initial", "bonds_intact", "u", "N_u", "n_clusters", "mean_cluster_size",
        "events", "iterations", "wall_s", "phi", "delta_hat", "friction", "m", "H_eff"}


@pytest.mark.parametrize("bad", [
    ["--phi", "0.5", "--delta-hat", "0.1", "--friction", "0.05", "--disk-radius", "2"],
    ["--phi", "2", "--delta-hat", "1.5", "--friction", "0.05", "--disk-radius", "2"],
    ["--phi", "2", "--delta-hat", "0.1", "--friction", "-1", "--disk-radius", "2"],
    ["--phi", "nan", "--delta-hat", "0.1", "--friction", "0.05", "--disk-radius", "2"],
    ["--phi", "2", "--delta-hat", "0.1", "--friction", "0.05", "--beads", "0"],
    ["--phi", "2", "--delta-hat", "0.1", "--friction", "0.05"],
])
def test_bad_parameters_exit_2_with_one_line(bad, capsys):
    try:
        rc = main(["simulate", *bad])
    except SystemExit as exc:  # argparse usage errors (a missing option) exit directly
        rc = exc.code
    assert rc == 2
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error:")


def test_bad_parameter_from_a_shell():
    proc = subprocess.run([sys.executable, "-m", "compare", "simulate", "--phi", "0.5",
                           "--delta-hat", "0.1", "--friction", "0.05", "--disk-radius", "2"],
                          capture_output=True, text=True)
    assert proc.returncode == 2
    assert proc.stderr.strip() == "error: phi must be >= 1.0, got 0.5"


def test_json_keys_and_out_dir(tmp_path, capsys):
    out = tmp_path / "run"
    rc = main(["simulate", "--phi", "2", "--delta-hat", "0.1", "--friction", "0.03",
               "--disk-radius", "3", "--json", "--out", str(out)])
    assert rc == 0
    s = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert KEYS <= set(s)
    assert s["M"] == 37 and s["u"] == 3 * 37 - s["bonds_intact"]
    assert json.loads((out / "summary.json").read_text()) == s | {"wall_s": s["wall_s"]}
    import dem

    assert dem.load_result(out / "state.npz").u == s["u"]


def test_human_summary_and_help(capsys):
    assert main(["simulate", "--phi", "1.2", "--delta-hat", "0.1", "--friction", "0.03",
                 "--beads", "7"]) == 0
    text = capsys.readouterr().out
    assert "u = 3M - B" in text and "N_u" in text
    with pytest.raises(SystemExit) as exc:
        main(["simulate", "--help"])
    assert exc.value.code == 0
    assert "--delta-hat" in capsys.readouterr().out


def test_simulate_offers_every_params_field_with_its_default_and_choices():
    import argparse
    import dataclasses

    from compare.cli import build_parser
    from dem.params import CHOICES

    sub = next(a for a in build_parser()._actions
               if isinstance(a, argparse._SubParsersAction)).choices["simulate"]
    options = {a.dest: a for a in sub._actions}
    for f in dataclasses.fields(dem.Params):
        assert f.name in options, f"--{f.name.replace('_', '-')} missing"
        opt = options[f.name]
        if f.default is dataclasses.MISSING:
            assert opt.required
        else:
            assert opt.default == f.default, f.name
        assert tuple(opt.choices or ()) == tuple(CHOICES.get(f.name, ())), f.name
        assert opt.help, f.name


def test_simulate_options_build_the_params_the_library_would():
    from compare.cli import build_parser
    from compare.cli.simulate import _params

    args = build_parser().parse_args(
        ["simulate", "--phi", "2", "--delta-hat", "0.1", "--friction", "0.05",
         "--disk-radius", "3", "--predictor", "secant", "--friction-scaling", "radius",
         "--tie-tolerance", "1e-6", "--bisection-tolerance", "0.01"])
    assert _params(args) == dem.Params(
        phi=2.0, delta_hat=0.1, friction=0.05, disk_radius=3.0, predictor="secant",
        friction_scaling="radius", tie_tolerance=1e-6, bisection_tolerance=0.01)
    bare = build_parser().parse_args(["simulate", "--phi", "2", "--delta-hat", "0.1",
                                      "--friction", "0.05", "--beads", "7"])
    assert _params(bare) == dem.Params(phi=2.0, delta_hat=0.1, friction=0.05, beads=7)
