"""Packaging: ``python -m vswim``, the example configs as package data (``vswim configs``,
``vswim init``), the project files (LICENSE, CHANGELOG, version), and (slow) a real
non-editable install into a fresh virtual environment, run outside the checkout."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import sysconfig
import tomllib
import zipfile
from pathlib import Path

import pytest

import vswim
from _cli import run_cli
from vswim.app import examples

ROOT = Path(__file__).resolve().parents[1]
CONFIGS = ROOT / "configs"
PYPROJECT = tomllib.loads((ROOT / "pyproject.toml").read_text())


def _shipped() -> list[str]:
    """Every config under configs/, as vswim names them."""
    return sorted(p.relative_to(CONFIGS).as_posix() for p in CONFIGS.rglob("*.toml"))


# --- python -m vswim -------------------------------------------------------------------------


def test_python_m_vswim_is_the_command():
    done = subprocess.run(
        [sys.executable, "-m", "vswim", "--version"], capture_output=True, text=True, cwd=ROOT
    )
    assert done.returncode == 0, done.stderr
    assert done.stdout.startswith(f"vswim {vswim.__version__} (jax ")
    done = subprocess.run([sys.executable, "-m", "vswim"], capture_output=True, text=True)
    assert done.returncode == 2 and done.stderr.startswith("vswim: error: ")


# --- vswim configs, vswim init ---------------------------------------------------------------


def test_examples_are_the_checkout_configs_in_an_editable_install():
    assert Path(str(examples.directory())) == CONFIGS
    assert sorted(examples.names()) == _shipped()
    assert "default.toml" in examples.names() and "sweeps/paper_map.toml" in examples.names()
    assert examples.summary("default") == "vswim default run (what `make run` runs)"


def test_vswim_configs_lists_every_shipped_config_with_its_summary():
    status, stdout, stderr = run_cli(["configs"])
    assert (status, stderr) == (0, "")
    lines = stdout.splitlines()
    assert lines[0] == f"example configs in {CONFIGS} (copy one with: vswim init NAME [DIR]):"
    listed = [line.split()[0] for line in lines[1:]]
    assert sorted(listed) == _shipped()
    assert any(line.endswith("The seed paper's phase problem") for line in lines)
    status, stdout, _ = run_cli(["configs", "--path"])
    assert (status, stdout) == (0, f"{CONFIGS}\n")


def test_vswim_init_copies_a_config_byte_for_byte_and_never_overwrites(tmp_path, monkeypatch):
    target = tmp_path / "runs" / "paper_phase.toml"
    status, stdout, stderr = run_cli(["init", "paper_phase", str(tmp_path / "runs")])
    assert (status, stderr) == (0, "")
    assert stdout == f"wrote {target}\nrun it with: vswim run {target}\n"
    assert target.read_bytes() == (CONFIGS / "paper_phase.toml").read_bytes()
    target.write_text("# edited\n")
    status, stdout, stderr = run_cli(["init", "paper_phase.toml", str(tmp_path / "runs")])
    assert (status, stdout) == (2, "")
    assert stderr == f"vswim: error: {str(target)!r} exists already; it is not overwritten\n"
    assert target.read_text() == "# edited\n"
    # a sweep config, into the current folder by default
    monkeypatch.chdir(tmp_path)
    status, stdout, _ = run_cli(["init", "sweeps/paper_map"])
    assert status == 0 and stdout.endswith("run it with: vswim sweep paper_map.toml\n")
    assert (tmp_path / "paper_map.toml").read_bytes() == (
        CONFIGS / "sweeps" / "paper_map.toml"
    ).read_bytes()


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["init", "nope"], "no example config 'nope' (`vswim configs` lists them)"),
        (["init", "../pyproject"], "no example config '../pyproject'"),
        (["init", "default", "FILE"], "DIR 'FILE' exists and is not a directory"),
        (["init", "default", "FILE/sub"], "DIR 'FILE/sub' cannot be created: 'FILE' is not a"),
        (["init"], "the following arguments are required: NAME"),
    ],
)
def test_vswim_init_refusals_exit_2_in_one_line(tmp_path, monkeypatch, argv, message):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "FILE").write_text("keep")
    status, stdout, stderr = run_cli(argv)
    assert (status, stdout) == (2, "")
    assert stderr.startswith("vswim: error: ") and message in stderr and stderr.count("\n") == 1
    assert sorted(p.name for p in tmp_path.iterdir()) == ["FILE"]


# --- project files ---------------------------------------------------------------------------


def test_the_wheel_takes_its_configs_from_the_top_level_folder():
    wheel = PYPROJECT["tool"]["hatch"]["build"]["targets"]["wheel"]
    assert wheel["force-include"] == {"configs": "vswim/configs"}
    assert not (ROOT / "src" / "vswim" / "configs").exists()  # one source: configs/


def test_license_changelog_and_version_scheme():
    project = PYPROJECT["project"]
    assert project["license"] == "MIT" and project["license-files"] == ["LICENSE"]
    text = (ROOT / "LICENSE").read_text()
    assert text.startswith("MIT License\n\nCopyright (c) 2026 the vswim developers\n")
    changelog = (ROOT / "CHANGELOG.md").read_text()
    assert "Keep a Changelog" in changelog and "## [Unreleased]" in changelog
    assert f"v{project['version']}" in changelog
    readme = (ROOT / "README.md").read_text()
    assert "vMAJOR.MINOR.PATCH" in readme and "CHANGELOG.md" in readme
    assert vswim.__version__ == project["version"]


def test_readme_says_how_to_reach_the_installed_command():
    readme = (ROOT / "README.md").read_text()
    assert ".venv/bin/vswim" in readme and ". .venv/bin/activate" in readme
    assert "python -m vswim" in readme and "vswim init NAME [DIR]" in readme


# --- a real install --------------------------------------------------------------------------


@pytest.mark.slow
def test_a_non_editable_install_runs_a_shipped_config_outside_the_checkout(tmp_path):
    """Build the wheel, install it (not editable) into a fresh venv whose dependencies come
    from this one, and from a folder outside the checkout: list the configs, copy one, run it."""
    built = subprocess.run(
        [sys.executable, "-m", "pip", "wheel", "--no-deps", "--quiet", str(ROOT), "-w",
         str(tmp_path / "dist")],
        capture_output=True, text=True,
    )  # fmt: skip
    if built.returncode and "hatchling" in built.stderr and "No matching" in built.stderr:
        pytest.skip("the build backend cannot be fetched (no package index)")
    assert built.returncode == 0, built.stderr
    (wheel,) = (tmp_path / "dist").glob("vswim-*.whl")
    with zipfile.ZipFile(wheel) as archive:
        packaged = sorted(
            n.removeprefix("vswim/configs/") for n in archive.namelist()
            if n.startswith("vswim/configs/")
        )  # fmt: skip
    assert packaged == _shipped()

    venv = tmp_path / "venv"
    subprocess.run([sys.executable, "-m", "venv", "--without-pip", str(venv)], check=True)
    python = venv / "bin" / "python"
    purelib = subprocess.run(
        [python, "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"],
        capture_output=True, text=True, check=True,
    ).stdout.strip()  # fmt: skip
    # the dependencies (jax, numpy, ...) from this environment; vswim from the wheel only
    ours = {sysconfig.get_paths()["purelib"], sysconfig.get_paths()["platlib"]}
    Path(purelib, "_vswim_test_deps.pth").write_text("\n".join(sorted(ours)) + "\n")
    installed = subprocess.run(
        [sys.executable, "-m", "pip", "--python", str(python), "install", "--no-deps",
         "--quiet", str(wheel)],
        capture_output=True, text=True,
    )  # fmt: skip
    assert installed.returncode == 0, installed.stderr

    work = tmp_path / "elsewhere"
    work.mkdir()
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "VIRTUAL_ENV")}

    def run(*argv: str | Path) -> subprocess.CompletedProcess[str]:
        return subprocess.run([str(a) for a in argv], cwd=work, env=env, capture_output=True,
                              text=True)  # fmt: skip

    where = run(python, "-c", "import vswim, vswim.app.examples as e; "
                "print(vswim.__file__); print(e.directory())")  # fmt: skip
    assert where.returncode == 0, where.stderr
    module, folder = where.stdout.split()
    assert Path(module).is_relative_to(venv) and Path(folder).is_relative_to(venv)
    vswim_bin = venv / "bin" / "vswim"
    listed = run(vswim_bin, "configs")
    assert listed.returncode == 0 and "paper_phase.toml" in listed.stdout, listed.stderr
    copied = run(vswim_bin, "init", "paper_phase", "runs")
    assert copied.returncode == 0, copied.stderr
    assert (work / "runs" / "paper_phase.toml").read_bytes() == (
        CONFIGS / "paper_phase.toml"
    ).read_bytes()
    done = run(python, "-m", "vswim", "run", "runs/paper_phase.toml", "--out", "out",
               "--no-figures")  # fmt: skip
    assert done.returncode == 0, done.stderr
    result = json.loads((work / "out" / "result.json").read_text())
    assert all(check["ok"] for check in result["expect"].values())
