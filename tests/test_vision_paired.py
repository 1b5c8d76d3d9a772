"""The paired judge of crackvision changes (benchmarks/study_vision_paired.py): its
criteria on hand-made readings, and a saved render read back to the loop's numbers."""

import json
import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))

import study_vision_paired as paired  # noqa: E402


def _rows(n_errs, l_err=0.02):
    return [{"state": f"s{i}", "N_err": e, "L_err": l_err, "A_err": 0.01,
             "image_only": 0.2, "truth_only": 0.2} for i, e in enumerate(n_errs)]


def test_a_clear_gain_passes():
    before = _rows([0.20, -0.15, 0.10, 0.05])
    after = _rows([0.05, -0.10, 0.08, 0.05])
    v = paired.verdict(before, after)
    # medians 0.125 -> 0.065, means 0.125 -> 0.07, worst 0.20 -> 0.10
    assert v["median_N"] == pytest.approx((0.125, 0.065))
    assert v["mean_N"] == pytest.approx((0.125, 0.07))
    assert (v["better"], v["worse"]) == (3, 0)  # s3 did not move
    assert v["passes"]


@pytest.mark.parametrize("before, after, failing", [
    # the median falls, but the worst state gets worse
    ([0.20, -0.15, 0.10, 0.05], [0.05, -0.06, 0.04, 0.30], "worst |N| does not rise"),
    # a gain under the least gain (1.5 points)
    ([0.20, -0.15, 0.10, 0.05], [0.19, -0.14, 0.10, 0.05], "median |N| falls"),
    # the median falls by 5 points, the worst stays, but the mean rises (0.10 -> 0.11)
    ([0.20, 0.10, 0.10, 0.10, 0.0], [0.20, 0.20, 0.05, 0.05, 0.05], "mean |N| does not rise"),
])
def test_each_criterion_can_fail(before, after, failing):
    v = paired.verdict(_rows(before), _rows(after))
    assert not v["checks"][failing] and not v["passes"]


def test_length_may_not_get_worse():
    v = paired.verdict(_rows([0.2, 0.2, 0.2]), _rows([0.1, 0.1, 0.1], l_err=0.03))
    assert not v["checks"]["median |L_c| does not rise"]


def test_the_readings_must_cover_the_same_states():
    with pytest.raises(ValueError, match="same states"):
        paired.verdict(_rows([0.1, 0.2]), _rows([0.1]))


def test_build_read_compare_end_to_end(tmp_path):
    # One small state: saved once (a second build makes nothing), read back to the
    # same numbers as the loop's own pass (bench_loop.loop_one), twice identically.
    import bench_loop

    params = dict(phi=2.0, delta_hat=0.1, friction=0.05, disk_radius=6)
    states = [("tiny", params, 8.0)]
    assert paired.build(tmp_path, states=states, progress=False) == 1
    assert paired.build(tmp_path, states=states, progress=False) == 0
    rows = paired.read(tmp_path)
    loop = bench_loop.loop_one(params)
    assert rows[0]["state"] == "tiny"
    assert rows[0]["N_err"] == pytest.approx(loop["N_cells_err"], rel=1e-12)
    assert rows[0]["L_err"] == pytest.approx(loop["L_err"], rel=1e-12)
    before, after = tmp_path / "before.json", tmp_path / "after.json"
    for path in (before, after):
        assert paired.main(["read", "--dir", str(tmp_path), "--out", str(path)]) == 0
    assert json.loads(before.read_text()) == json.loads(after.read_text())
    assert paired.main(["compare", str(before), str(after)]) == 0
    md = tmp_path / "judged.md"
    for _ in range(2):  # appended, atomically
        assert paired.main(["compare", str(before), str(after), "--out", str(md),
                            "--title", "nothing changed"]) == 0
    text = md.read_text()
    assert text.count("## nothing changed") == 2 and "Does NOT pass" in text


def test_missing_folder_is_a_clear_error(tmp_path, capsys):
    assert paired.main(["read", "--dir", str(tmp_path / "none"), "--out",
                        str(tmp_path / "r.json")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "no saved renders" in err[0]


def test_a_held_out_panel_has_only_seeded_states():
    # The perfect lattices dry to one state whatever the seed (ord-b, measured): a
    # held-out panel leaves them out rather than repeat the selection's own states.
    own = {name: p for name, p, _ in paired.panel_states()}
    held = {name: p for name, p, _ in paired.panel_states(11)}
    assert set(held) < set(own)
    for name, p in own.items():
        seeded = bool(p.get("disordered") or p.get("lattice_polydispersity"))
        assert (name in held) == seeded, name
    for name, p in held.items():
        assert p == {**own[name], "seed": 11}


def test_unknown_option_is_a_clear_error(tmp_path, capsys):
    assert paired.main(["read", "--dir", str(tmp_path), "--out", str(tmp_path / "r.json"),
                        "bridges=0"]) == 2
    assert "crackvision.analyze has no option bridges" in capsys.readouterr().err
