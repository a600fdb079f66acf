"""vswim.app.sweep: layout of grids and random samples, strict sweep configs, the paper's drift map
against the closed form U(Phi, rho) to the asymptotic error, two processes under
jax.distributed against one, an interrupted (killed) sweep resumed against an uninterrupted
one, memory bounded by the chunk size, the optimisation mode, and the command line."""

from __future__ import annotations

import json
import math
import os
import signal
import socket
import subprocess
import sys
import time
import tomllib
from pathlib import Path

import numpy as np
import pytest

import vswim
from _cli import run_cli
from vswim.app import sweep
from vswim.app.config import ConfigError

ROOT = Path(__file__).resolve().parents[1]
SWEEPS = ROOT / "configs" / "sweeps"
VSWIM = str(Path(sys.executable).parent / "vswim")
PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"
PHI_SECURE = (math.pi / 6, 5 * math.pi / 6)  # the paper's "secure" domain of angles


def _doc(axes: dict, sweep_keys: dict | None = None, eps: float = 1e-3, delta: float = 1e-3,
         hydro: str = "paper", samples: int = 16, **sections: dict) -> dict:  # fmt: skip
    """A sweep config document: the paper's harmonic stroke at theta = pi/2 by default."""
    doc = {
        "sweep": {"axes": axes} | (sweep_keys or {}),
        "robot": {"delta": delta},
        "stroke": {"eps": eps},
        "model": {"hydro": hydro, "samples": samples},
    }
    for name, table in sections.items():
        doc[name] = doc.get(name, {}) | table
    return doc


def _spec(*args, **kwargs) -> sweep.SweepSpec:
    return sweep.parse_sweep(_doc(*args, **kwargs), "test.toml")


def _paper_map(nphi: int, nrho: int, eps: float, delta: float, chunk: int = 4096):
    axes = {
        "Phi": {"low": PHI_SECURE[0], "high": PHI_SECURE[1], "num": nphi},
        "rho": {"low": 0.01, "high": 10.0, "num": nrho, "scale": "log"},
    }
    return _spec(axes, {"chunk": chunk}, eps=eps, delta=delta)


def _U(Phi, rho):
    """The paper's eq. V, written out here: U = 3 rho/(2 (1+2 rho)^3) [4 sin(1 - 6 rho cos^2)
    + rho / sin^2]."""
    s, c = np.sin(Phi), np.cos(Phi)
    return 3 * rho / (2 * (1 + 2 * rho) ** 3) * (4 * s * (1 - 6 * rho * c**2) + rho / s**2)


def _U_scale(Phi, rho):
    """The size of U's terms, |first| + |second| + |third|: the next order of the expansion
    is O(eps) and O(delta) relative to the terms, not to their sum (which vanishes on U = 0)."""
    s, c = np.sin(Phi), np.cos(Phi)
    return 3 * rho / (2 * (1 + 2 * rho) ** 3) * (4 * s * (1 + 6 * rho * c**2) + rho / s**2)


# --------------------------------------------------------------------------------------------
# Layout
# --------------------------------------------------------------------------------------------


def test_grid_chunks_cover_the_product_of_the_axes_in_c_order():
    axes = {
        "Phi": {"low": 0.5, "high": 2.5, "num": 5},
        "rho": [0.1, 0.3, 2.0],
        "eps": {"low": 1e-3, "high": 1e-1, "num": 2, "scale": "log"},
        "model": ["paper", "rpy"],
    }
    spec = _spec(axes, {"chunk": 7})
    assert spec.shape == (2, 5, 3, 2)
    assert (spec.points, spec.chunks_per_model, spec.chunks) == (30, 5, 10)
    phi, rho, eps = np.linspace(0.5, 2.5, 5), np.array([0.1, 0.3, 2.0]), np.array([1e-3, 1e-1])
    expected = np.meshgrid(phi, rho, eps, indexing="ij")  # C order: the last axis fastest
    for m in range(2):
        ranges = [spec.chunk_range(m * 5 + k) for k in range(5)]
        assert all(r[0] == m for r in ranges)
        assert [r[1] for r in ranges] == [0, 7, 14, 21, 28]
        assert ranges[-1][2] == 30
        got = [spec.coordinates(start, stop) for _, start, stop in ranges]
        for name, want in zip(("Phi", "rho", "eps"), expected, strict=True):
            np.testing.assert_allclose(np.concatenate([g[name] for g in got]), want.ravel(),
                                       rtol=1e-15)  # fmt: skip


def test_random_points_do_not_depend_on_the_chunk_size_and_follow_their_scale():
    axes = {"Phi": {"low": 0.5, "high": 2.5}, "rho": {"low": 0.01, "high": 10.0, "scale": "log"}}
    n = 20000
    small = _spec(axes, {"kind": "random", "points": n, "chunk": 7})
    large = _spec(axes, {"kind": "random", "points": n, "chunk": 4096})
    other = _spec(axes, {"kind": "random", "points": n, "seed": 1})
    a, b = small.coordinates(0, n), large.coordinates(0, n)
    for name in ("Phi", "rho"):
        np.testing.assert_array_equal(a[name], b[name])
    np.testing.assert_array_equal(small.coordinates(9000, 9013)["rho"], a["rho"][9000:9013])
    assert not np.any(other.coordinates(0, n)["Phi"] == a["Phi"])
    assert np.all((a["Phi"] >= 0.5) & (a["Phi"] < 2.5))
    assert np.all((a["rho"] >= 0.01) & (a["rho"] < 10.0))
    # uniform: mean (0.5 + 2.5)/2 = 1.5, standard deviation 2/sqrt(12) per point;
    # log-uniform: half the points below the geometric mean sqrt(0.01 * 10) (binomial)
    assert abs(np.mean(a["Phi"]) - 1.5) < 4 * (2 / math.sqrt(12)) / math.sqrt(n)
    assert abs(np.mean(a["rho"] < math.sqrt(0.1)) - 0.5) < 4 * 0.5 / math.sqrt(n)
    assert _covered(small) == n


def _covered(spec: sweep.SweepSpec) -> int:
    return sum(spec.chunk_range(c)[2] - spec.chunk_range(c)[1] for c in range(spec.chunks))


# --------------------------------------------------------------------------------------------
# Strict configs
# --------------------------------------------------------------------------------------------

_PHI = {"low": 0.5, "high": 2.5, "num": 3}


@pytest.mark.parametrize(
    ("doc", "where", "words"),
    [
        ({"robot": {"delta": 1e-3}}, "[sweep]", "missing"),
        (_doc({"Phi": _PHI}, {"chunks": 4}), "[sweep] chunks", "did you mean 'chunk'"),
        (_doc({"phi": _PHI}), "[sweep.axes] phi", "did you mean 'Phi'"),
        (_doc({"Phi": {"low": 0.5, "high": 4.0, "num": 3}}), "[sweep.axes] Phi",
         "at Phi = 4.0: Phi must lie in (0, pi)"),
        (_doc({"rho": {"low": 0.0, "high": 2.0, "num": 3, "scale": "log"}}),
         "[sweep.axes.rho] low", 'must be > 0 for scale = "log"'),
        (_doc({"Phi": {"low": 0.5, "high": 2.5}}), "[sweep.axes.Phi] num", "required for a grid"),
        (_doc({"Phi": _PHI}, {"kind": "random", "points": 10}), "[sweep.axes.Phi] num",
         "random sample"),
        (_doc({"Phi": {"low": 2.5, "high": 0.5, "num": 3}}), "[sweep.axes.Phi] high",
         "greater than low"),
        (_doc({"rho": [0.3, 0.2]}), "[sweep.axes] rho", "strictly increasing"),
        (_doc({"model": ["paper", "rpi"]}), "[sweep.axes] model", 'did you mean "rpy"'),
        (_doc({"eps": {"low": -0.1, "high": 0.1, "num": 3}}), "[sweep.axes] eps",
         "eps must lie in [0, inf)"),
        (_doc({"Phi": _PHI}, robot={"kind": "linear"}), "[sweep.axes] Phi", "V-robot"),
        (_doc({"theta": [1.0, 2.0]}, stroke={"initial": "random"}), "[sweep.axes] theta",
         'initial = "harmonic"'),
        (_doc({"theta": [1.0, 2.0]}, {"mode": "optimise"}), "[sweep.axes] theta",
         'stroke = "fixed"'),
        (_doc({"rho": [0.2, 0.3]}, {"mode": "optimise"}, objective={"geometry": ["rho"]}),
         "[sweep.axes] rho", "is optimised"),
        (_doc({"Phi": _PHI}, {"mode": "optimise"}, optimiser={"name": "lbfgsb"}),
         "[sweep] mode", '[optimiser] name = "lbfgsb" is driven from the host'),
        (_doc({"Phi": _PHI}, {"kind": "random"}), "[sweep] points", "required"),
        (_doc({"Phi": _PHI}, {"seed": 3}), "[sweep] seed", 'only to kind = "random"'),
        (_doc({"Phi": _PHI}, {"chunk": 0}), "[sweep] chunk", ">= 1"),
        (_doc({}), "[sweep] axes", "at least one axis"),
    ],
)  # fmt: skip
def test_bad_sweep_configs_are_refused_in_one_line_naming_the_key(doc, where, words):
    with pytest.raises(ConfigError) as info:
        sweep.parse_sweep(doc, "bad.toml")
    message = str(info.value)
    assert "\n" not in message
    assert message.startswith(f"bad.toml: {where}"), message
    assert words in message, message


def test_base_sections_are_checked_by_the_config_module():
    with pytest.raises(ConfigError, match=r"^bad.toml: \[modle\]: unknown section"):
        sweep.parse_sweep(_doc({"Phi": _PHI}) | {"modle": {}}, "bad.toml")


@pytest.mark.parametrize("path", sorted(SWEEPS.glob("*.toml")), ids=lambda p: p.name)
def test_shipped_sweep_configs_load(path):
    spec = sweep.load_sweep(path)
    assert spec.total >= 1000 and spec.fingerprint() == sweep.load_sweep(path).fingerprint()


# --------------------------------------------------------------------------------------------
# The paper's map against the closed form
# --------------------------------------------------------------------------------------------


def _map_error(result: sweep.SweepResult, eps: float, delta: float):
    """``|V / (eps^2 delta) - U|`` over the size of U's terms, on the whole grid."""
    Phi, rho = np.meshgrid(result.axes["Phi"], result.axes["rho"], indexing="ij")
    v = result.fields["drift"][0] / (eps**2 * delta)
    return np.abs(v - _U(Phi, rho)) / _U_scale(Phi, rho)


def _check_paper_extrema(summary: dict, tol: float) -> None:
    """docs/model.md §3: max V = 0.47 eps^2 delta at Phi = pi/2, rho = 0.27; min -0.26 at
    Phi = 0.69, rho = 1.65 (or its mirror pi - 0.69), each to one unit of the last printed
    digit (``tol`` on the locations, for the grid's resolution)."""
    top, bottom = summary["max"]["refined"], summary["min"]["refined"]
    assert round(top["value"], 2) == 0.47
    assert abs(top["at"]["Phi"] - math.pi / 2) <= tol and abs(top["at"]["rho"] - 0.27) <= tol
    assert round(bottom["value"], 2) == -0.26
    phi = min(bottom["at"]["Phi"], math.pi - bottom["at"]["Phi"])
    assert abs(phi - 0.69) <= tol and abs(bottom["at"]["rho"] - 1.65) <= tol


def test_paper_map_agrees_with_the_closed_form_to_the_asymptotic_error(tmp_path):
    """The paper model at eps = delta = 1e-3 on an 81 x 61 map: V / (eps^2 delta) = U up to
    corrections O(eps) + O(delta) relative to U's terms (order-one coefficient, bound 2), and
    the error falls tenfold with eps and delta (it is the asymptotic error, not noise)."""
    results = {}
    for small in (1e-3, 1e-4):
        spec = _paper_map(81, 61, small, small, chunk=1500)
        results[small] = sweep.run_sweep(spec, tmp_path / f"{small:g}", figures=False)
    err3, err4 = _map_error(results[1e-3], 1e-3, 1e-3), _map_error(results[1e-4], 1e-4, 1e-4)
    assert np.all(results[1e-3].fields["feasible"])
    assert err3.max() <= 2 * (1e-3 + 1e-3)
    assert 8 <= err3.max() / err4.max() <= 12.5
    _check_paper_extrema(results[1e-3].description["summary"][0], tol=0.01)


def test_sweep_points_are_what_simulate_gives(tmp_path):
    spec = _paper_map(9, 7, 1e-2, 1e-2, chunk=20)
    result = sweep.run_sweep(spec, tmp_path, figures=False)
    for i, j in ((0, 0), (4, 3), (8, 6)):
        Phi, rho = result.axes["Phi"][i], result.axes["rho"][j]
        res = vswim.simulate(vswim.VRobot(Phi, rho, 1e-2), vswim.harmonic_stroke(np.pi / 2),
                             eps=1e-2, hydro="paper", samples=16)  # fmt: skip
        # the drift is a 1e-4 fraction of the velocities averaged: rounding is amplified
        np.testing.assert_allclose(result.fields["drift"][0, i, j], res.drift, rtol=1e-9)
        np.testing.assert_allclose(result.fields["power"][0, i, j], res.power, rtol=1e-12)
        np.testing.assert_allclose(result.fields["clearance"][0, i, j],
                                   np.min(res.clearance), rtol=1e-12)  # fmt: skip


@pytest.mark.slow
def test_shipped_million_point_map_agrees_with_the_closed_form(tmp_path):
    """configs/sweeps/paper_map.toml: 10^6 points (about 15 s on 2 cores)."""
    spec = sweep.load_sweep(SWEEPS / "paper_map.toml")
    assert spec.total == 10**6
    result = sweep.run_sweep(spec, tmp_path, figures=True)
    assert np.all(result.fields["feasible"])
    assert _map_error(result, 1e-3, 1e-3).max() <= 2 * (1e-3 + 1e-3)
    _check_paper_extrema(result.description["summary"][0], tol=0.01)


# --------------------------------------------------------------------------------------------
# Processes, interruption, memory
# --------------------------------------------------------------------------------------------


def _write_config(path: Path, doc: dict) -> Path:
    def value(v):
        if isinstance(v, dict):
            return "{" + ", ".join(f"{k} = {value(x)}" for k, x in v.items()) + "}"
        return json.dumps(v)

    lines = []
    for section, table in doc.items():
        lines.append(f"[{section}]")
        lines += [f"{k} = {value(v)}" for k, v in table.items() if k != "axes"]
        if section == "sweep":
            lines.append("[sweep.axes]")
            lines += [f"{k} = {value(v)}" for k, v in table["axes"].items()]
    path.write_text("\n".join(lines) + "\n")
    assert tomllib.loads(path.read_text()) == doc
    return path


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _env() -> dict[str, str]:
    env = dict(os.environ, JAX_PLATFORMS="cpu")
    env.pop("XLA_FLAGS", None)  # one CPU device per process, as in this process
    return env


def test_two_processes_give_the_one_process_result(tmp_path):
    doc = _doc({"Phi": {"low": 0.6, "high": 2.5, "num": 30}, "rho": {"low": 0.1, "high": 3.0,
               "num": 40, "scale": "log"}}, {"chunk": 250})  # fmt: skip
    config = _write_config(tmp_path / "two.toml", doc)
    one = sweep.run_sweep(sweep.load_sweep(config), tmp_path / "one", figures=False)
    port = _free_port()
    command = [VSWIM, "sweep", str(config), "--out", str(tmp_path / "two"), "--no-figures",
               "--coordinator", f"127.0.0.1:{port}", "--num-processes", "2"]  # fmt: skip
    pipes = {"stdout": subprocess.PIPE, "stderr": subprocess.PIPE, "text": True}
    procs = [subprocess.Popen([*command, "--process-id", str(i)], env=_env(), **pipes)
             for i in (0, 1)]  # fmt: skip
    outs = [p.communicate(timeout=240) for p in procs]
    assert [p.returncode for p in procs] == [0, 0], outs
    assert (tmp_path / "two" / "sweep.npz").read_bytes() == (
        tmp_path / "one" / "sweep.npz"
    ).read_bytes()
    described = json.loads((tmp_path / "two" / "sweep.json").read_text())
    assert described["run"]["processes"] == 2
    assert described["summary"] == one.description["summary"]
    # chunk c went to process c % 2: process 0 computed chunks 0, 2 and 4 (250 + 250 + 200
    # of the 1200 points), process 1 the rest
    assert described["run"]["points"] == 700 and described["run"]["chunks"] == 3
    # stderr is not a terminal: no progress bar, no line per chunk
    assert not any("sweep" in err or "points" in err for _, err in outs), outs


def test_two_forced_cpu_devices_shard_each_chunk_and_agree_to_rounding(tmp_path):
    """Each chunk split over 2 devices: the shards have another shape than on one device, so
    XLA may round differently; the drift, a 1e-4 fraction of the velocities it averages at
    eps = delta = 1e-2, agrees to about 1e-16 / 1e-4 of its size, the rest to float64."""
    doc = _doc({"Phi": {"low": 0.6, "high": 2.5, "num": 25}, "rho": [0.1, 0.5, 2.0]},
               {"chunk": 30}, eps=1e-2, delta=1e-2)  # fmt: skip
    config = _write_config(tmp_path / "dev.toml", doc)
    one = sweep.run_sweep(sweep.load_sweep(config), tmp_path / "one", figures=False)
    env = _env() | {"XLA_FLAGS": "--xla_force_host_platform_device_count=2"}
    argv = [VSWIM, "sweep", str(config), "--out", str(tmp_path / "two"), "--no-figures", "-q"]
    done = subprocess.run(argv, env=env, capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    two = sweep.load_result(tmp_path / "two")
    assert two.description["run"]["devices_per_process"] == 2
    for name, rtol in (("drift", 1e-9), ("power", 1e-14), ("clearance", 1e-14)):
        a, b = one.fields[name], two.fields[name]
        np.testing.assert_allclose(b, a, rtol=0, atol=rtol * np.abs(a).max())


def _drift_doc(num: int, chunk: int) -> dict:
    axes = {"Phi": {"low": 0.6, "high": 2.5, "num": num}, "rho": [0.2, 0.5, 1.0, 2.0]}
    return _doc(axes, {"chunk": chunk})


def test_a_killed_sweep_resumed_gives_the_uninterrupted_result(tmp_path):
    config = _write_config(tmp_path / "kill.toml", _drift_doc(20000, 500))  # 160 chunks
    spec = sweep.load_sweep(config)
    whole = tmp_path / "whole"
    sweep.run_sweep(spec, whole, figures=False)
    out = tmp_path / "killed"
    proc = subprocess.Popen(
        [VSWIM, "sweep", str(config), "--out", str(out), "--no-figures", "--quiet"],
        env=_env(), stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
    )  # fmt: skip
    deadline = time.monotonic() + 120
    while len(list(out.glob("chunks/chunk_*.npz"))) < 3 and time.monotonic() < deadline:
        time.sleep(0.005)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    finished = len(list(out.glob("chunks/chunk_*.npz")))
    assert 3 <= finished < spec.chunks, "the kill must land in the middle of the sweep"
    assert not (out / "sweep.npz").exists()
    # a torn write leaves only a hidden temporary file; a damaged chunk counts as not done
    (out / "chunks" / ".chunk_000159.npz.1.deadbeef.tmp").write_bytes(b"partial")
    damaged = sorted(out.glob("chunks/chunk_*.npz"))[0]
    damaged.write_bytes(damaged.read_bytes()[:100])
    with pytest.raises(sweep.SweepUsageError, match="pass --resume"):
        sweep.run_sweep(spec, out, figures=False)
    resumed = sweep.run_sweep(spec, out, resume=True, figures=False)
    assert resumed.description["run"]["chunks"] == spec.chunks - finished + 1
    assert (out / "sweep.npz").read_bytes() == (whole / "sweep.npz").read_bytes()
    assert not list(out.glob("chunks/.*.tmp"))  # the torn write is cleaned up


def test_an_interrupted_sweep_resumes_and_refuses_another_sweeps_directory(tmp_path):
    spec = sweep.parse_sweep(_drift_doc(300, 100))
    whole = sweep.run_sweep(spec, tmp_path / "whole", figures=False)

    def interrupt(report: sweep.ChunkReport) -> None:
        if report.done >= 500:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        sweep.run_sweep(spec, tmp_path / "cut", figures=False, progress=interrupt)
    assert len(list((tmp_path / "cut").glob("chunks/chunk_*.npz"))) == 5
    resumed = sweep.run_sweep(spec, tmp_path / "cut", resume=True, figures=False)
    assert resumed.description["run"]["chunks"] == spec.chunks - 5
    for name in spec.fields:
        np.testing.assert_array_equal(resumed.fields[name], whole.fields[name])
    other = sweep.parse_sweep(_drift_doc(301, 100))
    with pytest.raises(sweep.SweepUsageError, match="another sweep"):
        sweep.run_sweep(other, tmp_path / "cut", resume=True, figures=False)


_MEMORY_SCRIPT = """
import json, sys, tracemalloc
import jax
jax.config.update("jax_enable_x64", True)
from vswim.app import sweep
peaks = {}
for k, num in enumerate((100, 100, 400, 400)):
    axes = {"Phi": {"low": 0.6, "high": 2.5, "num": num},
            "rho": {"low": 0.1, "high": 3.0, "num": num, "scale": "log"}}
    doc = {"sweep": {"axes": axes, "chunk": 4096}, "robot": {"delta": 1e-3},
           "stroke": {"eps": 1e-3}, "model": {"hydro": "paper", "samples": 16}}
    spec = sweep.parse_sweep(doc, "test.toml")  # num^2 points, 7 fields
    tracemalloc.start()
    sweep.run_sweep(spec, f"{sys.argv[1]}/{k}", figures=False)
    peaks[k] = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
print(json.dumps(peaks))
"""


def test_memory_is_bounded_by_the_chunk_not_the_number_of_points(tmp_path):
    """Host allocations (tracemalloc sees numpy's) of a sweep 16 times larger stay within a
    small fraction of one of its fields: nothing is held per point, chunks are streamed
    (what grows is only the list of each axis's values in sweep.json). Measured in a fresh
    process: inside the whole suite, state left by earlier tests made the larger sweep's peak
    about 0.35 MB higher now and then (never when this test ran alone)."""
    done = subprocess.run(
        [sys.executable, "-c", _MEMORY_SCRIPT, str(tmp_path)], env=_env(), capture_output=True,
        text=True, timeout=600,
    )  # fmt: skip
    assert done.returncode == 0, done.stderr
    peaks = {int(k): v for k, v in json.loads(done.stdout.split("\n")[-2]).items()}
    one_field = 8 * 400**2
    # each size's second run: its first also holds what is built once per size (tracing and
    # compiling the program of a new last chunk, 1.7 MB here), which no number of points repeats
    assert peaks[3] - peaks[1] < 0.25 * one_field, peaks
    assert peaks[3] < one_field, peaks


@pytest.mark.slow
def test_ten_million_point_sweep_runs_within_two_gigabytes(tmp_path):
    """configs/sweeps/paper_map.toml on a 3200 x 3125 grid, figures included, in a fresh
    process: its peak resident memory (about 45 s on 2 cores)."""
    doc = tomllib.loads((SWEEPS / "paper_map.toml").read_text())
    doc["sweep"]["axes"]["Phi"]["num"], doc["sweep"]["axes"]["rho"]["num"] = 3200, 3125
    config = _write_config(tmp_path / "big.toml", doc)
    script = (
        "import resource, sys; from vswim.app.cli import main; status = main(sys.argv[1:]); "
        "print(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss); sys.exit(status)"
    )
    argv = ["sweep", str(config), "--out", str(tmp_path / "big"), "--quiet"]
    done = subprocess.run([sys.executable, "-c", script, *argv], env=_env(), capture_output=True,
                          text=True)  # fmt: skip
    assert done.returncode == 0, done.stderr
    peak_kib = int(done.stdout.split()[-1])  # Linux: kibibytes
    assert peak_kib * 1024 < 2 * 1024**3, f"peak RSS {peak_kib / 1024:.0f} MiB"
    assert json.loads((tmp_path / "big" / "sweep.json").read_text())["points"] == 10**7


@pytest.mark.slow
def test_device_benchmark_quick_run_writes_its_json(tmp_path):
    path = tmp_path / "bench.json"
    subprocess.run([sys.executable, str(ROOT / "benchmarks" / "sweep_devices.py"), "--quick",
                    "--json", str(path)], check=True, capture_output=True)  # fmt: skip
    report = json.loads(path.read_text())
    for variant in ("same chunk", "same shard"):
        rates = report["variants"][variant]["points_per_second"]
        assert rates["1"] > 0 and rates["2"] > 0


# --------------------------------------------------------------------------------------------
# Optimisation per point
# --------------------------------------------------------------------------------------------


def test_optimise_mode_finds_the_best_phase_at_every_point(tmp_path):
    """The paper's phase problem at eps = 0.1: theta* = pi/2 exactly at Phi = pi/2 (the
    mirror symmetry Phi -> pi - Phi maps theta to pi - theta), elsewhere a maximum of the
    simulated drift over theta (checked against vswim.simulate on either side)."""
    doc = _doc({"Phi": [1.2, math.pi / 2], "rho": [0.3, 1.0]}, {"mode": "optimise"}, eps=0.1,
               delta=0.01, objective={"kind": "drift", "stroke": "phase"})  # fmt: skip
    result = sweep.run_sweep(sweep.parse_sweep(doc), tmp_path, figures=True)
    theta, value = result.fields["theta"][0], result.fields["value"][0]
    assert np.all(result.fields["converged"]) and np.all(result.fields["feasible"])
    np.testing.assert_allclose(theta[1], np.pi / 2, atol=1e-6)
    for j, rho in enumerate((0.3, 1.0)):

        def drift(th, rho=rho):
            return float(vswim.simulate(vswim.VRobot(1.2, rho, 0.01), vswim.harmonic_stroke(th),
                                        eps=0.1, hydro="paper", samples=16).drift)  # fmt: skip

        best = drift(theta[0, j])
        np.testing.assert_allclose(value[0, j], best, rtol=1e-9)
        assert best >= max(drift(theta[0, j] - 1e-3), drift(theta[0, j] + 1e-3))
        assert theta[0, j] != pytest.approx(np.pi / 2, abs=1e-3)  # shifted at finite eps
    np.testing.assert_allclose(result.fields["value_asymptotic"][0],
                               0.1**2 * 0.01 * _U(np.array([[1.2, 1.2], [np.pi / 2] * 2]),
                                                  np.array([[0.3, 1.0]] * 2)))  # fmt: skip
    for name in ("best_value_map", "phase_shift_map", "value_ratio_map"):
        assert (tmp_path / f"{name}.png").read_bytes().startswith(PNG_SIGNATURE)


# --------------------------------------------------------------------------------------------
# Command line and figures
# --------------------------------------------------------------------------------------------


def test_cli_sweep_writes_npz_json_and_maps_then_refuses_to_overwrite(tmp_path):
    axes = {"Phi": {"low": 0.5, "high": 2.6, "num": 24},
            "rho": {"low": 0.05, "high": 5.0, "num": 20, "scale": "log"}}  # fmt: skip
    doc = _doc(axes, {"chunk": 200})
    config = _write_config(tmp_path / "map.toml", doc)
    out = tmp_path / "map"
    status, stdout, stderr = run_cli(["sweep", str(config), "--out", str(out)])
    assert status == 0, stderr
    assert stderr == ""  # not a terminal: no progress bar, no line per chunk
    assert "paper: max V / (eps^2 delta) = " in stdout
    for name in ("drift_map", "drift_ratio_map", "efficiency_map"):
        assert (out / f"{name}.png").read_bytes().startswith(PNG_SIGNATURE)
    described = json.loads((out / "sweep.json").read_text())
    assert described["shape"] == [1, 24, 20] and described["dims"] == ["model", "Phi", "rho"]
    assert described["figures"] == ["drift_map.png", "drift_ratio_map.png", "efficiency_map.png"]
    with np.load(out / "sweep.npz") as data:
        assert data["drift"].shape == (1, 24, 20)
        np.testing.assert_array_equal(data["axis_rho"], np.geomspace(0.05, 5.0, 20))
    status, _, stderr = run_cli(["sweep", str(config), "--out", str(out)])
    assert status == 2 and "--resume" in stderr and stderr.count("\n") == 1
    status, _, _ = run_cli(["sweep", str(config), "--out", str(out), "--resume", "--quiet"])
    assert status == 0


def test_cli_sweep_progress_is_the_run_bar_on_a_terminal_and_quiet_silences_it(tmp_path):
    axes = {"Phi": {"low": 0.5, "high": 2.6, "num": 12}, "rho": [0.1, 0.3, 1.0]}
    config = _write_config(tmp_path / "bar.toml", _doc(axes, {"chunk": 12}))
    status, _, stderr = run_cli(["sweep", str(config), "--out", str(tmp_path / "a"),
                                 "--no-figures"], tty=True)  # fmt: skip
    assert status == 0, stderr
    assert "sweep (compiling)" in stderr  # before the first chunk is done
    assert "point/s" in stderr and "36.0/36.0" in stderr and "3 chunk(s) of 3, paper" in stderr
    assert "writing sweep.npz and the maps" in stderr
    assert "chunk 1/3" not in stderr  # no line per chunk
    status, _, stderr = run_cli(["sweep", str(config), "--out", str(tmp_path / "b"),
                                 "--no-figures", "--quiet"], tty=True)  # fmt: skip
    assert (status, stderr) == (0, "")


@pytest.mark.parametrize(
    ("extra", "words"),
    [
        (["--num-processes", "2", "--process-id", "2"], "smaller than --num-processes"),
        (["--num-processes", "0"], "must be an integer >= 1"),
    ],
)
def test_cli_sweep_usage_errors(tmp_path, extra, words):
    config = _write_config(tmp_path / "c.toml", _drift_doc(3, 10))
    status, _, stderr = run_cli(["sweep", str(config), "--out", str(tmp_path / "o"), *extra])
    assert status == 2 and words in stderr
    assert not (tmp_path / "o").exists()


def test_cli_sweep_bad_config_writes_nothing(tmp_path):
    config = tmp_path / "bad.toml"
    config.write_text('[sweep.axes]\nPhi = [0.5, 1.0]\nrhoo = [0.3]\n[model]\nhydro = "paper"\n')
    status, _, stderr = run_cli(["sweep", str(config), "--out", str(tmp_path / "o")])
    assert status == 2 and "[sweep.axes] rhoo = [0.3]: unknown key; did you mean 'rho'?" in stderr
    assert not (tmp_path / "o").exists()


def test_random_sample_over_models_draws_a_scatter_map_per_model(tmp_path):
    axes = {"Phi": {"low": 0.6, "high": 2.5}, "rho": {"low": 0.05, "high": 5.0, "scale": "log"},
            "model": ["paper", "oseen"]}  # fmt: skip
    spec = _spec(axes, {"kind": "random", "points": 600, "chunk": 256}, eps=1e-2, delta=1e-2)
    result = sweep.run_sweep(spec, tmp_path, figures=True)
    assert result.models == ("paper", "oseen") and result.fields["drift"].shape == (2, 600)
    coords = spec.coordinates(0, 600)
    np.testing.assert_array_equal(result.fields["Phi"][1], coords["Phi"])
    # the same points under both models: the physical coupling is half the paper's
    ratio = result.fields["drift_asymptotic"][1] / result.fields["drift_asymptotic"][0]
    np.testing.assert_allclose(ratio, 0.5, rtol=1e-12)
    assert sorted(result.description["figures"]) == sorted(
        f"{n}_{m}.png" for n in ("drift_map", "drift_ratio_map", "efficiency_map")
        for m in ("paper", "oseen")
    )  # fmt: skip


# --------------------------------------------------------------------------------------------
# Resolution: a few points simulated again at four times the samples
# --------------------------------------------------------------------------------------------


def _change(a: float, b: float, floor: float) -> float:
    """``|a - b| / max(|a|, |b|, floor)`` (README: sweep.json's ``resolution_error``)."""
    return abs(a - b) / max(abs(a), abs(b), floor)


def _point_errors(robot, stroke, eps: float, n: int, value=None, unit=0.0) -> dict[str, float]:
    """The relative change of each period-mean field from ``n`` to ``4 n`` samples under
    ``rpy``, with the floors of the README (1e-8 of the mean body speed for the drift, ...;
    the objective's natural unit ``unit`` for its ``value``)."""
    coarse, fine = (vswim.simulate(robot, stroke, eps=eps, hydro="rpy", samples=k)
                    for k in (n, 4 * n))  # fmt: skip
    speed = 1e-8 * float(np.mean(np.linalg.norm(np.asarray(fine.body_velocity), axis=1)))
    power = float(fine.power)
    floors = {"drift": speed, "power": 1e-8 * float(np.mean(np.abs(fine.instantaneous_power))),
              "efficiency": float(np.sum(robot.drag_radii())) * speed**2 / power,
              "rotation": 2 * np.pi * speed}  # fmt: skip
    if "efficiency_pull" in fine._fields:  # E_pull = D V^2 / P, its floor that of D
        floors["efficiency_pull"] = float(fine.pull_drag) * speed**2 / power
    out = {k: _change(float(getattr(coarse, k)), float(getattr(fine, k)), f)
           for k, f in floors.items()}  # fmt: skip
    if value is not None:
        out["value"] = _change(value(coarse), value(fine), unit)
    return out


def test_an_under_resolved_sweep_reports_its_resolution_error_and_warns(tmp_path):
    axes = {"Phi": {"low": 0.9, "high": 2.2, "num": 4}, "eps": [0.1, 0.2, 0.3]}
    doc = _doc(axes, eps=0.3, delta=0.05, hydro="rpy", samples=6, robot={"rho": 0.3})
    config = _write_config(tmp_path / "coarse.toml", doc)
    status, stdout, stderr = run_cli(["sweep", str(config), "--out", str(tmp_path / "o"),
                                      "--no-figures"])  # fmt: skip
    assert status == 0, stderr
    result = sweep.load_result(tmp_path / "o")
    entry, error = result.description["resolution"], result.description["resolution_error"]
    assert (entry["samples"], entry["check_samples"]) == (6, 24)
    # every point is feasible: the first, the last and three evenly spaced between (flat order)
    assert [p["index"] for p in entry["points"]] == [0, 3, 6, 8, 11]
    for p in entry["points"]:
        Phi, eps = p["at"]["Phi"], p["at"]["eps"]
        i, j = divmod(p["index"], 3)
        assert (Phi, eps) == (result.axes["Phi"][i], result.axes["eps"][j])
        robot = vswim.VRobot(Phi, 0.3, 0.05)
        expected = _point_errors(robot, vswim.harmonic_stroke(np.pi / 2), eps, 6)
        for key, value in expected.items():
            assert p["error"][key] == pytest.approx(value, rel=1e-9, abs=1e-15), key
        assert p["at_samples"]["drift"] == pytest.approx(result.fields["drift"][0, i, j],
                                                         rel=1e-9)  # fmt: skip
    assert set(error) == {*expected, "max"}
    for key in expected:
        assert error[key] == max(p["error"][key] for p in entry["points"])
    assert error["max"] > 1e-6 and not entry["ok"]
    assert f"largest relative change {error['max']:.2g}" in stdout
    lines = [line for line in stderr.splitlines() if "warning" in line]
    assert len(lines) == 1 and lines[0] == f"vswim: warning: {entry['warning']}"
    assert "the period means are not resolved in time at 5 of the 5 points checked" in lines[0]
    assert "raise samples in [model] (e.g. to 12) and sweep again" in lines[0]


def test_an_optimisation_sweep_checks_the_optimal_stroke(tmp_path):
    doc = _doc({"Phi": [1.2, 1.6], "rho": [0.3]}, {"mode": "optimise"}, eps=0.3, delta=0.05,
               hydro="rpy", samples=6, objective={"kind": "drift", "stroke": "phase"},
               optimiser={"steps": 4, "starts": 1})  # fmt: skip
    result = sweep.run_sweep(sweep.parse_sweep(doc), tmp_path, figures=False)
    entry = result.description["resolution"]
    pull = ["efficiency_pull"] if "efficiency_pull" in result.fields else []
    assert entry["fields"] == ["drift", "power", "efficiency", *pull, "rotation", "value"]
    assert [p["index"] for p in entry["points"]] == [0, 1]
    for p in entry["points"]:
        j = p["index"]
        theta, value = result.fields["theta"][0, j, 0], result.fields["value"][0, j, 0]
        assert p["at_samples"]["value"] == pytest.approx(value, rel=1e-9)
        robot = vswim.VRobot(p["at"]["Phi"], 0.3, 0.05)
        expected = _point_errors(robot, vswim.harmonic_stroke(theta), 0.3, 6,
                                 value=lambda period: float(period.drift),
                                 unit=0.3**2 * 0.05)  # V in its unit eps^2 delta  # fmt: skip
        for key, change in expected.items():
            assert p["error"][key] == pytest.approx(change, rel=1e-6, abs=1e-15), key
    assert result.description["resolution_error"]["max"] > 1e-6
    assert "samples in [model]" in entry["warning"]
