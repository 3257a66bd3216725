"""moments, nu and plot-nu on the command line."""
import json

import mpmath as mp
import pytest

from chainsplit.cli import main


def test_nu_json(capsys):
    assert main(["nu", "--theta-max", "30deg", "--dim", "3", "--digits", "25", "--json"]) == 0
    rec = json.loads(capsys.readouterr().out)
    for key in ("law", "dim", "theta_max", "digits", "a0", "a2", "alpha", "beta", "nu", "error"):
        assert key in rec
    assert rec["digits"] == 25 and len(rec["nu"].replace(".", "").lstrip("0")) == 25
    # a0 = atanh(sin th)/th for the uniform-angle law (closed form)
    with mp.workdps(40):
        th = mp.pi / 6
        assert abs(mp.mpf(rec["a0"]) - mp.atanh(mp.sin(th)) / th) < mp.mpf(10) ** -24


def test_a0_inf(capsys):
    assert main(["moments", "--theta-max", "pi/2", "--json"]) == 0
    rec = json.loads(capsys.readouterr().out)
    assert rec["a0"] == "inf" and "nu" not in rec


@pytest.mark.parametrize("args,word", [(["--theta-max=-1deg"], "theta_max"), (["--theta-max", "nan"], "theta_max"),
                                       (["--theta-max", "1", "--dim", "1"], "--dim"),
                                       (["--theta-max", "1", "--law", "x"], "law")])
def test_errors(args, word, capsys):
    assert main(["nu", *args]) == 2
    assert word in capsys.readouterr().err


def test_plot_nu(tmp_path, capsys):
    assert main(["plot-nu", "--dims", "2,3", "--out", str(tmp_path / "f.png")]) == 0
    assert (tmp_path / "f.png").stat().st_size > 10_000 and (tmp_path / "f.pdf").exists()
    assert main(["plot-nu", "--dims", "2,x"]) == 2


def test_transport_of_a_mean_field_layer(capsys):
    # the nonlinear solver behind `chainsplit transport` for a mean-field scene: a thin
    # layer (1.7 lambda) on a coarse grid; its record and its refusals by name
    assert main(["transport", "confined-mean-field", "--set", "geometry.height=30", "--angles", "21", "--json"]) == 0
    rec = json.loads(capsys.readouterr().out)
    assert rec["solver"].startswith("mean-field")
    assert rec["converged"] and rec["force_error"] < 2e-3 and len(rec["pass_history"]) == rec["passes"]
    # force: what the bottom and the top take, plus the cutoff's share, is the load (to the grid's loss);
    # the top's z force is negative (chains leaving upward)
    assert rec["top_force_z"] <= 0.0
    assert rec["bottom_integral"] + rec["top_force_z"] + rec["dropped_force"] == pytest.approx(1.0, abs=0.02)
    assert main(["transport", "confined-mean-field", "--angles", "20"]) == 2
    assert "n_theta = 20" in capsys.readouterr().err
    assert main(["transport", "confined-mean-field", "--cells", "10"]) == 2
    # a box (absorbing sides, a point load) goes to the box solver: a thin, narrow one here
    assert main(["transport", "fig4", "--set", "medium.kind=mean-field", "--set", "geometry.height=20", "--set",
                 "geometry.width=60", "--angles", "15", "--json"]) == 0
    box = json.loads(capsys.readouterr().out)
    assert box["solver"].startswith("mean-field box") and box["converged"]
    assert len(box["bottom_profile"]) == len(box["x"]) and box["side_force_z"] > 0
    assert box["bottom_integral"] + box["side_force_z"] + box["top_force_z"] + box["dropped_force"] == \
        pytest.approx(1.0, abs=0.03)
    assert main(["transport", "fig4", "--set", "medium.kind=mean-field", "--cells", "10"]) == 2
    assert "--cells" in capsys.readouterr().err
    # --extrapolate: 9, 17 and 33 angles, the order measured, each grid's values recorded
    assert main(["transport", "confined-mean-field", "--set", "geometry.height=10", "--angles", "9",
                 "--extrapolate", "--json"]) == 0
    ext = json.loads(capsys.readouterr().out)["extrapolated"]
    assert [g["angles"] for g in ext["grids"]] == [9, 17, 33]
    assert set(ext["stress_ratio_mid"]) == {"value", "error", "order"}


def test_transport_of_a_3d_mean_field_layer(capsys):
    # geometry.dim = 3 goes to the polar-node solver (numerics.transport.merging3d); --angles
    # sets its nodes, --extrapolate refines them twice
    base = ["transport", "confined-mean-field", "--set", "geometry.dim=3", "--set", "geometry.width=100",
            "--set", "geometry.height=30"]
    assert main(base + ["--angles", "5", "--extrapolate", "--json"]) == 0
    rec = json.loads(capsys.readouterr().out)
    assert rec["converged"] and rec["top_force_z"] <= 0.0
    assert rec["bottom_integral"] + rec["top_force_z"] + rec["dropped_force"] == pytest.approx(1.0, abs=0.02)
    assert [g["angles"] for g in rec["extrapolated"]["grids"]] == [5, 9, 17]
    assert main(base + ["--angles", "4"]) == 2
    assert "n_polar = 4" in capsys.readouterr().err


def test_mean_field_extrapolation_in_the_angles_is_closer_than_its_finest_grid():
    # the extrapolation from 9, 17 and 33 angles against a direct solution on 129 angles
    # (whose own angular error is about 1/16 of the 33-angle one at the order measured,
    # about 2): closer than the finest grid, and within its stated error
    from chainsplit.numerics.mc.scene import load
    from chainsplit.numerics.transport.merging import MergeGrid, solve_scene, solve_scene_extrapolated
    sc = load("confined-mean-field", ["geometry.height=30"])
    finest, ext = solve_scene_extrapolated(sc, MergeGrid(9, 2))
    ref = solve_scene(sc, MergeGrid(129, 2)).summary()
    for key in ("stress_ratio_mid", "bottom_integral"):
        e, fine = ext[key], finest.summary()[key]
        assert abs(e.value - ref[key]) < 0.5 * abs(fine - ref[key]), (key, e, fine, ref[key])
        assert abs(e.value - ref[key]) < e.error, (key, e, ref[key])
