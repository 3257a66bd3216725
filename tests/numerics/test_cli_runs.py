"""The command line's handling of output folders, resumes and bad sizes."""
import json
import re

from chainsplit.cli import main


def test_a_new_run_does_not_overwrite_another_without_force(tmp_path, capsys):
    out = str(tmp_path / "run")
    assert main(["simulate", "fig4", "--samples", "4", "--seed", "3", "--out", out, "--set",
                 "geometry.height=40", "--json"]) == 0
    first = json.loads(capsys.readouterr().out)
    assert main(["simulate", "fig4", "--samples", "4", "--out", out, "--set", "geometry.height=40"]) == 2
    err = capsys.readouterr().err
    assert "holds another run (scene fig4, seed 3, 4 samples)" in err and "--force" in err
    # --resume with nothing given reuses the stored seed, samples and settings
    assert main(["simulate", "fig4", "--resume", "--out", out, "--json"]) == 0
    again = json.loads(capsys.readouterr().out)
    assert again["seed"] == 3 and again["samples"] == 4
    assert again["bottom_integral"] == first["bottom_integral"]
    # a differing value is named with both values
    assert main(["simulate", "fig4", "--resume", "--out", out, "--set", "geometry.height=50"]) == 2
    assert re.search(r"geometry.height = 40(\.0)?, but this command gives 50", capsys.readouterr().err)
    assert main(["simulate", "fig4", "--resume", "--out", out, "--seed", "4"]) == 2
    assert "seed 3, but --seed 4 was given" in capsys.readouterr().err
    assert main(["simulate", "fig4", "--samples", "4", "--seed", "5", "--out", out, "--force", "--set",
                 "geometry.height=40", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["seed"] == 5


def test_a_scene_too_large_for_memory_is_refused_before_it_starts(tmp_path, capsys):
    out = tmp_path / "huge"
    assert main(["simulate", "fig4", "--set", "geometry.height=1e9", "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert "geometry.height = 1e+09" in err and "must be <=" in err
    assert not out.exists()   # nothing started


def test_derive_json_writes_nothing_and_bad_out_is_clean(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert main(["derive", "--dim", "2", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["poisson"]
    assert list(tmp_path.iterdir()) == []
    assert main(["derive", "--out", "/proc/nope"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("chainsplit derive: error: --out /proc/nope: cannot create the folder") and "Traceback" not in err
