"""``vswim run`` interrupted and resumed: a real ``vswim run`` subprocess is stopped partway by
SIGINT or SIGKILL (after its checkpoint has appeared), resumed with ``--resume DIR``, and must
write the very bytes of an uninterrupted run; repeated runs must too.

The problem (a free two-mode stroke at ``eps = 0.3``, 16 samples, two starts) takes about 36
L-BFGS steps, so a signal sent a few steps in lands well before the end; the tests check that
it did (the checkpoint's step is strictly between 0 and the last step).
"""

from __future__ import annotations

import json
import os
import re
import shlex
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from _cli import run_cli
from vswim.app import checkpoint
from vswim.app.io import write_atomic

CONFIG = """\
[robot]
kind = "v"
Phi = 1.5707963267948966
rho = 0.15
delta = 0.05

[stroke]
eps = 0.3
modes = 2
initial = "harmonic"
theta = 1.5707963267948966
seed = 3

[model]
hydro = "rpy"
samples = 16

[objective]
kind = "efficiency"
stroke = "fourier"
budget = "amplitude"

[optimiser]
name = "lbfgs"
steps = 60
tolerance = 1e-12
rtol = 1e-15
starts = 2

[output]
dir = "unused"
figures = false
"""
FILES = ("result.json", "result.npz", checkpoint.NAME)


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    """The config file and the folder of an uninterrupted run (in this process)."""
    root = tmp_path_factory.mktemp("resume")
    config = root / "small.toml"
    config.write_text(CONFIG)
    out = root / "reference"
    status, _, stderr = run_cli(["run", str(config), "--out", str(out)])
    assert status == 0, stderr
    return config, out


def _steps(out: Path) -> int:
    return json.loads((out / "result.json").read_text())["history"]["steps_taken"]


def _checkpoint_step(out: Path) -> int | None:
    try:
        return int(checkpoint.read_header(out / checkpoint.NAME)["step"])
    except checkpoint.CheckpointError:
        return None


def _signal_when(argv: list[str], out: Path, signum: int, step: int):
    """Start ``vswim run ARGV``; as soon as its checkpoint reaches ``step``, send ``signum``.
    Returns ``(exit status, stderr, step seen)``."""
    proc = subprocess.Popen(
        [sys.executable, "-m", "vswim.app.cli", *argv],
        stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True,
    )  # fmt: skip
    seen = None
    try:
        deadline = time.monotonic() + 300
        while proc.poll() is None and time.monotonic() < deadline:
            seen = _checkpoint_step(out)
            if seen is not None and seen >= step:
                proc.send_signal(signum)
                break
            time.sleep(0.002)
        _, stderr = proc.communicate(timeout=300)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    return proc.returncode, stderr, seen


def _assert_same_files(out: Path, reference: Path) -> None:
    for name in FILES:
        assert (out / name).read_bytes() == (reference / name).read_bytes(), name


def test_sigint_saves_progress_and_resume_gives_the_same_files(reference, tmp_path):
    config, ref = reference
    out = tmp_path / "run"
    # no periodic checkpoint after step 0: what is saved beyond it, SIGINT saved
    argv = ["run", str(config), "--out", str(out), "--checkpoint-every", "1000"]
    status, stderr, seen = _signal_when(argv, out, signal.SIGINT, 0)
    assert seen == 0 and status == 130
    saved = _checkpoint_step(out)
    assert saved is not None and 1 <= saved < _steps(ref)
    assert not (out / "result.json").exists()
    # one line that says where the state is and how to go on; then do exactly that
    assert stderr.count("\n") == 1 and stderr.startswith(f"vswim: interrupted; step {saved} is")
    command = stderr.partition("continue with: ")[2].strip()
    assert command == f"vswim run {shlex.quote(str(config))} --resume {shlex.quote(str(out))}"
    status, stdout, _ = run_cli(shlex.split(command)[1:])
    assert status == 0 and "wrote" in stdout
    _assert_same_files(out, ref)


def test_sigkill_then_resume_gives_the_same_files(reference, tmp_path):
    config, ref = reference
    out = tmp_path / "run"
    argv = ["run", str(config), "--out", str(out), "--checkpoint-every", "0"]
    status, _, seen = _signal_when(argv, out, signal.SIGKILL, 3)
    assert status == -signal.SIGKILL and seen is not None and seen >= 3
    saved = _checkpoint_step(out)
    assert saved is not None and seen <= saved < _steps(ref)
    assert not (out / "result.json").exists()
    # what a writer killed between writing and renaming leaves (pid 2**22 + 1 cannot exist)
    stale = out / f".{checkpoint.NAME}.{2**22 + 1}.0123abcd.tmp"
    stale.write_bytes(b"partial")
    status, _, stderr = run_cli(["run", str(config), "--resume", str(out)])
    assert status == 0, stderr
    _assert_same_files(out, ref)
    assert sorted(p.name for p in out.iterdir()) == sorted(FILES)  # the stale file is gone


def test_repeated_runs_give_identical_files(reference, tmp_path):
    config, ref = reference
    out = tmp_path / "again"
    done = subprocess.run(
        [sys.executable, "-m", "vswim.app.cli", "run", str(config), "--out", str(out)],
        capture_output=True, text=True, timeout=300,
    )  # fmt: skip
    assert done.returncode == 0, done.stderr
    _assert_same_files(out, ref)  # another process, the same bytes


def test_resuming_a_finished_run_rewrites_the_same_files(reference, tmp_path):
    config, ref = reference
    out = tmp_path / "copy"
    shutil.copytree(ref, out)
    (out / "result.json").unlink()
    (out / "result.npz").write_bytes(b"stale")
    status, _, stderr = run_cli(["run", str(config), "--resume", str(out)])
    assert status == 0, stderr
    _assert_same_files(out, ref)


def test_checkpoint_holds_the_config_and_every_leaf(reference):
    _, ref = reference
    header = checkpoint.read_header(ref / checkpoint.NAME)
    result = json.loads((ref / "result.json").read_text())
    assert header["format"] == "vswim-checkpoint" and header["version"] == checkpoint.VERSION
    assert header["step"] == result["history"]["steps_taken"]
    assert header["config"] == result["config"] and header["versions"] == result["versions"]
    assert header["overrides"] == {"steps": None, "starts": None}
    assert header["origins"] == ["configured", "random"]
    with np.load(ref / checkpoint.NAME) as npz:
        names = [n for n in npz.files if n.startswith("leaves/")]
        assert len(names) == len(header["leaves"])
        paths = [leaf["path"] for leaf in header["leaves"]]
        history = npz[names[paths.index(".loss_history")]]
    assert ".opt_state[0].diff_params_memory['coefficients']" in paths  # L-BFGS memory
    objective = np.array(result["history"]["scaled_value_per_start"])
    np.testing.assert_array_equal(-history, objective)


@pytest.mark.parametrize(
    ("edit", "message"),
    [
        ("missing", r"cannot resume: '.*' has no checkpoint\.npz"),
        ("config", r"another config \(\[model\] samples = 16 in the checkpoint, 17 here\)"),
        ("steps", r"another config \(\[optimiser\] steps = 60 in the checkpoint, 30 here\)"),
        ("out", r"--out .* and --resume .* differ"),
        ("corrupt", r"is not a readable vswim checkpoint"),
    ],
)
def test_resume_refuses_what_would_not_continue_the_same_run(reference, tmp_path, edit, message):
    config, ref = reference
    out = tmp_path / "copy"
    shutil.copytree(ref, out)
    argv = ["run", str(config), "--resume", str(out)]
    if edit == "missing":
        (out / checkpoint.NAME).unlink()
    elif edit == "config":
        other = tmp_path / "other.toml"
        other.write_text(CONFIG.replace("samples = 16", "samples = 17"))
        argv[1] = str(other)
    elif edit == "steps":
        argv += ["--steps", "30"]
    elif edit == "out":
        argv += ["--out", str(tmp_path / "elsewhere")]
    else:
        data = (out / checkpoint.NAME).read_bytes()
        (out / checkpoint.NAME).write_bytes(data[: len(data) // 3])
    before = {p.name: p.read_bytes() for p in out.iterdir()}
    status, stdout, stderr = run_cli(argv)
    assert status == 2 and stdout == "" and stderr.count("\n") == 1
    assert stderr.startswith("vswim: error: ")
    assert re.search(message, stderr), stderr
    assert {p.name: p.read_bytes() for p in out.iterdir()} == before  # nothing touched
    assert not (tmp_path / "elsewhere").exists()


def test_lbfgsb_run_refuses_to_resume_naming_the_optimiser(tmp_path):
    config = tmp_path / "lbfgsb.toml"
    config.write_text(CONFIG.replace('name = "lbfgs"', 'name = "lbfgsb"'))
    out = tmp_path / "run"
    status, _, stderr = run_cli(["run", str(config), "--out", str(out)])
    assert status == 0, stderr
    before = {p.name: p.read_bytes() for p in out.iterdir()}
    status, stdout, stderr = run_cli(["run", str(config), "--resume", str(out)])
    assert status == 2 and stdout == "" and stderr.count("\n") == 1
    assert '[optimiser] name = "lbfgsb"' in stderr and "without --resume" in stderr
    assert {p.name: p.read_bytes() for p in out.iterdir()} == before


def test_checkpoint_write_is_atomic_and_durable(tmp_path, monkeypatch):
    target = tmp_path / checkpoint.NAME
    write_atomic(target, b"old")
    synced: list[int] = []
    real_fsync = os.fsync
    monkeypatch.setattr(os, "fsync", lambda fd: (synced.append(fd), real_fsync(fd))[1])

    def fail(src, dst):
        raise OSError("disk full")

    monkeypatch.setattr(os, "replace", fail)
    with pytest.raises(OSError, match="disk full"):
        write_atomic(target, b"new")
    assert target.read_bytes() == b"old" and [p.name for p in tmp_path.iterdir()] == [target.name]
    assert synced  # the temporary file was flushed to disk before the rename
    monkeypatch.undo()
    write_atomic(target, b"new")
    assert target.read_bytes() == b"new" and [p.name for p in tmp_path.iterdir()] == [target.name]
