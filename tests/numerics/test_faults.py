"""Checkpoints and workers under injected faults: each fault is followed by a resume (or
survived in flight), and the final numbers must equal an uninterrupted run's bit for bit.

The faults: a chunk file corrupted (one byte flipped), truncated, emptied or deleted; a
garbled meta.json; a worker process killed once (survived) or every time (the run stops
with a clear message and --resume finishes it); the parent killed while writing a chunk
and just after renaming it (before its checksum is recorded).
"""
import json
import os
import subprocess
import sys

import numpy as np
import pytest

from chainsplit.cli import main
from chainsplit.numerics.mc.run import WorkerLost, run
from chainsplit.numerics.mc.scene import from_dict
from chainsplit.numerics.mc.store import StoreError

SAMPLES, SEED, CHUNK = 12, 5, 2


def scene():
    return from_dict({"geometry": {"width": 120.0, "height": 40.0},
                      "effects": {"merging": True, "small_forces": "cutoff", "cutoff": 1e-4}}, "fault-test")


@pytest.fixture(scope="module")
def reference():
    return run(scene(), SAMPLES, seed=SEED, chunk=CHUNK).data


def same(a, b):
    assert a.keys() == b.keys()
    for k in a:
        np.testing.assert_array_equal(a[k], b[k], err_msg=k)


def chunk_file(folder, i):
    return folder / "chunks" / f"chunk_{i:06d}.npz"


def flip_byte(f):
    blob = bytearray(f.read_bytes())
    blob[len(blob) // 2] ^= 0xFF
    f.write_bytes(bytes(blob))


@pytest.mark.parametrize("damage,word", [
    (flip_byte, "corrupt"),
    (lambda f: f.write_bytes(f.read_bytes()[: f.stat().st_size // 3]), "truncated"),
    (lambda f: f.write_bytes(b""), "empty"),
    (lambda f: f.unlink(), None),
])
def test_damaged_chunk_is_recomputed(tmp_path, reference, damage, word):
    out = tmp_path / "run"
    run(scene(), SAMPLES, seed=SEED, chunk=CHUNK, out=out)
    damage(chunk_file(out, 3))
    again = run(scene(), SAMPLES, seed=SEED, chunk=CHUNK, out=out, resume=True)
    same(reference, again.data)
    if word:
        assert list(again.recomputed) == [3] and word in again.recomputed[3]
        assert word in json.loads((out / "run.json").read_text())["recomputed_chunks"]["3"]
    else:                      # a missing chunk is simply computed, not "recomputed"
        assert again.recomputed == {}
    # and the resumed folder is itself sound: a second resume reuses every chunk
    assert run(scene(), SAMPLES, seed=SEED, chunk=CHUNK, out=out, resume=True).recomputed == {}


def test_cli_names_the_recomputed_chunk(tmp_path, capsys):
    out = tmp_path / "cli"
    args = ["simulate", "fig4", "--samples", "8", "--seed", "2", "--set", "geometry.height=40", "--out", str(out)]
    assert main(args) == 0
    flip_byte(chunk_file(out, 1))
    capsys.readouterr()
    assert main(args + ["--resume"]) == 0
    err = capsys.readouterr().err
    assert "chunk 1 was recomputed" in err and "corrupt" in err


def test_garbled_meta_is_reported(tmp_path, reference):
    out = tmp_path / "run"
    run(scene(), SAMPLES, seed=SEED, chunk=CHUNK, out=out)
    (out / "chunks" / "meta.json").write_text('{"scene": {"geometry": ')
    with pytest.raises(StoreError, match=r"meta.json is garbled .*6 chunk file\(s\).*without --resume"):
        run(scene(), SAMPLES, seed=SEED, chunk=CHUNK, out=out, resume=True)
    (out / "chunks" / "meta.json").write_text("[1, 2]")
    with pytest.raises(StoreError, match="garbled"):
        run(scene(), SAMPLES, seed=SEED, chunk=CHUNK, out=out, resume=True)
    # without --resume the run starts over and gives the reference numbers
    same(reference, run(scene(), SAMPLES, seed=SEED, chunk=CHUNK, out=out).data)


def test_killed_worker_is_survived(tmp_path, reference, monkeypatch, capsys):
    # the worker that starts chunk 2 dies once; the pool is replaced and chunk 2 rerun
    monkeypatch.setenv("CHAINSPLIT_FAULT_KILL_WORKER", f"2,{tmp_path / 'died'}")
    r = run(scene(), SAMPLES, seed=SEED, chunk=CHUNK, workers=2, out=tmp_path / "run")
    assert (tmp_path / "died").exists() and r.pool_restarts == 1
    assert "restart 1 of 2" in capsys.readouterr().err
    same(reference, r.data)


def test_worker_that_always_dies_stops_cleanly_and_resume_finishes(tmp_path, reference, monkeypatch, capsys):
    out = tmp_path / "run"
    monkeypatch.setenv("CHAINSPLIT_FAULT_KILL_WORKER", "4")
    with pytest.raises(WorkerLost, match=r"died 3 times.*chunks are saved in .*--resume to finish"):
        run(scene(), SAMPLES, seed=SEED, chunk=CHUNK, workers=2, out=out)
    saved = json.loads((out / "chunks" / "meta.json").read_text())["checksums"]
    assert "4" not in saved and len(saved) >= 1
    # the CLI says it in one line and exits 1 (no traceback)
    capsys.readouterr()
    args = ["simulate", "fig4", "--samples", "20", "--seed", "2", "--workers", "2",
            "--set", "geometry.height=30", "--out", str(tmp_path / "cli")]
    assert main(args) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert err[-1].startswith("chainsplit simulate: worker processes died 3 times") and "Traceback" not in "".join(err)
    monkeypatch.delenv("CHAINSPLIT_FAULT_KILL_WORKER")
    again = run(scene(), SAMPLES, seed=SEED, chunk=CHUNK, workers=2, out=out, resume=True)
    same(reference, again.data)


_CHILD = """
import sys
from chainsplit.numerics.mc.run import run
from chainsplit.numerics.mc.scene import from_dict
s = from_dict({"geometry": {"width": 120.0, "height": 40.0},
               "effects": {"merging": True, "small_forces": "cutoff", "cutoff": 1e-4}}, "fault-test")
run(s, %d, seed=%d, chunk=%d, out=sys.argv[1])
""" % (SAMPLES, SEED, CHUNK)


@pytest.mark.parametrize("when", ["WRITING", "SAVED"])
def test_parent_killed_while_saving_a_chunk(tmp_path, reference, when):
    out = tmp_path / "run"
    env = os.environ | {f"CHAINSPLIT_FAULT_KILL_PARENT_{when}": "2"}
    p = subprocess.run([sys.executable, "-c", _CHILD, str(out)], env=env, capture_output=True, text=True)
    assert p.returncode == 70, p.stderr
    assert not (out / "run.json").exists()
    if when == "WRITING":      # killed before the rename: a temporary file, no chunk 2
        assert not chunk_file(out, 2).exists()
    else:                      # killed after the rename: chunk 2 complete but unrecorded
        assert chunk_file(out, 2).exists()
    again = run(scene(), SAMPLES, seed=SEED, chunk=CHUNK, out=out, resume=True)
    same(reference, again.data)
    assert list(again.recomputed) == ([2] if when == "SAVED" else [])
    assert not list((out / "chunks").glob(".*tmp*"))
