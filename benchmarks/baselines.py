"""Baselines for the V-robot simulation: what a user would write instead of vswim.

* :func:`simulate_numpy`: the natural vectorised NumPy version, batched over ``B`` robots and
  strokes and ``N`` samples. It builds the ``6 x 6`` resistance of every sample with
  broadcasting (``paper``: directly; ``rpy``: ``np.linalg.inv`` of the mobility), forms
  ``T^T R T`` and solves the ``3 x 3`` rigid-body system with ``np.linalg.solve``: the same
  physics as :func:`vswim.dynamics.instantaneous`.
* :func:`simulate_c`: the compiled limit, a tight single-threaded C loop compiled here by the
  system compiler (``cc -O3 -march=native -shared -fPIC``, loaded with ctypes). By the mirror
  symmetry of the robot and its stroke only ``U_x`` is unknown and the x-force balance is
  linear in it; per sample the loop does the Fourier synthesis from a table of
  ``cos(k tau_j), sin(k tau_j)`` built once per call, one ``sin``/``cos`` pair of ``phi`` (which
  the compiler merges into one ``sincos``), and the closed form of
  :func:`vswim.robots.v.mirror_instantaneous` in scalar arithmetic: for ``paper`` the drift
  alone takes one division, with power the four entries of the arrowhead matrix; for ``rpy``
  its Schur complement. Everything that does not depend on the sample (drag radii, couplings,
  the coefficients times ``eps`` and ``k``) is hoisted out of the loop; nothing is allocated in
  it. ``power=False`` skips the power.
* :func:`simulate_numba`: the same x-force balance under ``paper`` in numba (one thread), written
  plainly (``cos``/``sin`` of ``k tau`` per mode and sample, the pair tensors
  ``S = (I + n n^T) / r`` entry by entry), always with the power.

All take arrays ``Phi, rho, delta, eps`` of shape ``(B,)`` and Fourier coefficients
``cos, sin`` of shape ``(B, 2, K)`` (rows ``l~``, ``phi~``; see :mod:`vswim.stroke`) and return
the period means ``(drift, power)``, each of shape ``(B,)``. Only NumPy, ctypes (and numba) here:
no JAX.
"""

from __future__ import annotations

import atexit
import ctypes
import os
import shutil
import subprocess
import tempfile
from pathlib import Path

import numpy as np

__all__ = [
    "C_FLAGS",
    "c_available",
    "c_compiler",
    "c_status",
    "numba_available",
    "simulate_c",
    "simulate_numba",
    "simulate_numpy",
]


# --- NumPy, vectorised --------------------------------------------------------------------


def _synthesise(Phi, eps, cos, sin, samples):
    """Shape ``q`` and rate ``dq/dtau``, each ``(B, N, 2)``."""
    tau = 2.0 * np.pi * np.arange(samples) / samples
    k = np.arange(1, cos.shape[-1] + 1, dtype=float)
    ct, st = np.cos(tau[:, None] * k), np.sin(tau[:, None] * k)  # (N, K)
    q_tilde = np.einsum("nk,bik->bni", ct, cos) + np.einsum("nk,bik->bni", st, sin)
    rate = np.einsum("nk,bik->bni", k * ct, sin) - np.einsum("nk,bik->bni", k * st, cos)
    q0 = np.stack([np.ones_like(Phi), Phi], axis=-1)  # (B, 2)
    e = eps[:, None, None]
    return q0[:, None, :] + e * q_tilde, e * rate


def _body(q, q_rate):
    """Sphere positions and shape velocities in the body frame, each ``(B, N, 3, 2)``."""
    l, phi = q[..., 0], q[..., 1]
    dl, dphi = q_rate[..., 0], q_rate[..., 1]
    c, s = np.cos(phi), np.sin(phi)
    zero = np.zeros_like(l)
    b = np.stack(
        [np.stack([zero, zero], -1), np.stack([l * c, l * s], -1), np.stack([l * c, -l * s], -1)],
        axis=-2,
    )
    vx, vy = dl * c - l * s * dphi, dl * s + l * c * dphi
    v = np.stack(
        [np.stack([zero, zero], -1), np.stack([vx, vy], -1), np.stack([vx, -vy], -1)], axis=-2
    )
    return b, v


def resistance_numpy(hydro, b, drag_radii, delta):
    """``R`` of shape ``(B, N, 6, 6)`` for positions ``b`` ``(B, N, 3, 2)``, radii ``(B, 3)``."""
    n_s = b.shape[-2]
    r = b[..., None, :, :] - b[..., :, None, :]  # r[.., nu, mu] = b_mu - b_nu
    eye_s = np.eye(n_s, dtype=bool)
    dist = np.where(eye_s, 1.0, np.sqrt(np.sum(r**2, axis=-1)))  # (B, N, 3, 3)
    n = r / dist[..., None]
    nn = n[..., :, None] * n[..., None, :]  # (B, N, 3, 3, 2, 2)
    i2 = np.eye(2)
    d = delta[:, None, None, None, None, None]
    r_nu = drag_radii[:, None, :, None, None, None]
    r_mu = drag_radii[:, None, None, :, None, None]
    if hydro == "paper":
        pair = -d * r_nu * r_mu * (i2 + nn) / dist[..., None, None]
        self_block = r_nu * i2
    elif hydro == "rpy":
        a = (2.0 * delta[:, None] / 3.0) * drag_radii  # (B, 3)
        s2 = (a[:, None, :, None] ** 2 + a[:, None, None, :] ** 2) / dist**2
        s2 = s2[..., None, None]
        pair = 0.5 * d * ((1.0 + s2 / 3.0) * i2 + (1.0 - s2) * nn) / dist[..., None, None]
        self_block = i2 / r_nu
    else:
        raise ValueError(f"the NumPy baseline has no model {hydro!r}; use 'paper' or 'rpy'")
    blocks = np.where(eye_s[..., None, None], self_block, pair)  # (B, N, 3, 3, 2, 2)
    matrix = blocks.transpose(0, 1, 2, 4, 3, 5).reshape(*b.shape[:2], 2 * n_s, 2 * n_s)
    return matrix if hydro == "paper" else np.linalg.inv(matrix)


def simulate_numpy(Phi, rho, delta, eps, cos, sin, *, hydro="paper", samples=64):
    """Drift ``<U_x>`` and power ``<-F . v>`` of ``B`` V-robots, each ``(B,)`` (see module doc)."""
    Phi, rho, delta, eps = (np.asarray(x, dtype=float) for x in (Phi, rho, delta, eps))
    q, q_rate = _synthesise(Phi, eps, np.asarray(cos, float), np.asarray(sin, float), samples)
    b, v_shape = _body(q, q_rate)
    r0 = 3.0 / (1.0 + 2.0 * rho)
    drag_radii = np.stack([r0, rho * r0, rho * r0], axis=-1)  # (B, 3)
    resistance = resistance_numpy(hydro, b, drag_radii, delta)
    ones, zeros = np.ones(b.shape[:-1]), np.zeros(b.shape[:-1])
    modes = np.stack(
        [
            np.stack([ones, zeros], -1).reshape(*b.shape[:2], -1),
            np.stack([zeros, ones], -1).reshape(*b.shape[:2], -1),
            np.stack([-b[..., 1], b[..., 0]], -1).reshape(*b.shape[:2], -1),
        ],
        axis=-1,
    )  # (B, N, 6, 3)
    v_shape = v_shape.reshape(*b.shape[:2], -1)
    modes_r = np.swapaxes(modes, -1, -2) @ resistance  # T^T R, (B, N, 3, 6)
    w = np.linalg.solve(modes_r @ modes, -(modes_r @ v_shape[..., None]))[..., 0]
    v = (modes @ w[..., None])[..., 0] + v_shape
    power = np.einsum("bni,bni->bn", v, (resistance @ v[..., None])[..., 0])
    return w[..., 0].mean(axis=1), power.mean(axis=1)


# --- numba, closed form ---------------------------------------------------------------------

try:
    import numba

    numba_available = True
except ImportError:  # the bench extra is not installed
    numba = None
    numba_available = False

_kernel = None


def _build_kernel():
    njit = numba.njit

    @njit(inline="always")
    def pair(rx, ry):
        """Entries ``(S_xx, S_xy, S_yy)`` of ``S = (I + n n^T) / r``."""
        dist = np.sqrt(rx * rx + ry * ry)
        nx, ny = rx / dist, ry / dist
        return (1.0 + nx * nx) / dist, nx * ny / dist, (1.0 + ny * ny) / dist

    @njit(cache=False)
    def kernel(Phi, rho, delta, eps, cos, sin, samples, drift, power):
        n_batch, n_modes = cos.shape[0], cos.shape[2]
        for i in range(n_batch):
            r0 = 3.0 / (1.0 + 2.0 * rho[i])
            r1 = rho[i] * r0
            c01 = -delta[i] * r0 * r1  # coupling of pairs (0, 1) and (0, 2)
            c12 = -delta[i] * r1 * r1
            e = eps[i]
            u_sum = 0.0
            p_sum = 0.0
            for j in range(samples):
                tau = 2.0 * np.pi * j / samples
                lt = 0.0
                pt = 0.0
                dl = 0.0
                dp = 0.0
                for k in range(n_modes):
                    kk = k + 1.0
                    ck, sk = np.cos(kk * tau), np.sin(kk * tau)
                    lt += cos[i, 0, k] * ck + sin[i, 0, k] * sk
                    pt += cos[i, 1, k] * ck + sin[i, 1, k] * sk
                    dl += kk * (sin[i, 0, k] * ck - cos[i, 0, k] * sk)
                    dp += kk * (sin[i, 1, k] * ck - cos[i, 1, k] * sk)
                l = 1.0 + e * lt
                phi = Phi[i] + e * pt
                dl *= e
                dp *= e
                cp, sp = np.cos(phi), np.sin(phi)
                x1, y1 = l * cp, l * sp  # sphere 1; sphere 2 at (x1, -y1); sphere 0 at 0
                # shape velocities: sphere 0 at rest in the body frame, sphere 2 mirrors 1
                v1x, v1y = dl * cp - l * sp * dp, dl * sp + l * cp * dp
                v2x, v2y = v1x, -v1y
                a_xx, a_xy, _ = pair(x1, y1)  # r = b1 - b0
                b_xx, b_xy, _ = pair(x1, -y1)  # r = b2 - b0
                g_xx, g_xy, g_yy = pair(0.0, -2.0 * y1)  # r = b2 - b1
                # total x-force: -(coef * U + const) = 0
                coef = r0 + 2.0 * r1 + 2.0 * (c01 * (a_xx + b_xx) + c12 * g_xx)
                const = (
                    r1 * (v1x + v2x)
                    + c01 * (a_xx * v1x + a_xy * v1y)  # sphere 0 feels 1
                    + c01 * (b_xx * v2x + b_xy * v2y)  # sphere 0 feels 2
                    + c12 * (g_xx * v2x + g_xy * v2y)  # sphere 1 feels 2
                    + c12 * (g_xx * v1x + g_xy * v1y)  # sphere 2 feels 1
                )
                u = -const / coef
                # velocities with the rigid motion; power = v^T R v
                w0x = u
                w1x, w1y = v1x + u, v1y
                w2x, w2y = v2x + u, v2y
                p = r0 * w0x * w0x + r1 * (w1x * w1x + w1y * w1y + w2x * w2x + w2y * w2y)
                p += 2.0 * c01 * (w0x * (a_xx * w1x + a_xy * w1y))
                p += 2.0 * c01 * (w0x * (b_xx * w2x + b_xy * w2y))
                pair12 = w1x * (g_xx * w2x + g_xy * w2y) + w1y * (g_xy * w2x + g_yy * w2y)
                p += 2.0 * c12 * pair12
                u_sum += u
                p_sum += p
            drift[i] = u_sum / samples
            power[i] = p_sum / samples

    return kernel


def simulate_numba(Phi, rho, delta, eps, cos, sin, *, samples=64):
    """Drift and power of ``B`` V-robots under ``paper`` from the closed-form x-force balance.

    Requires numba (``pip install -e '.[bench]'``); the first call compiles.
    """
    global _kernel
    if not numba_available:
        raise ImportError("simulate_numba needs numba: pip install -e '.[bench]'")
    if _kernel is None:
        _kernel = _build_kernel()
    Phi, rho, delta, eps = (np.ascontiguousarray(x, dtype=float) for x in (Phi, rho, delta, eps))
    cos, sin = np.ascontiguousarray(cos, dtype=float), np.ascontiguousarray(sin, dtype=float)
    drift, power = np.empty(Phi.shape[0]), np.empty(Phi.shape[0])
    _kernel(Phi, rho, delta, eps, cos, sin, samples, drift, power)
    return drift, power


# --- C, closed form -------------------------------------------------------------------------

C_FLAGS = ("-O3", "-march=native", "-shared", "-fPIC")

C_SOURCE = r"""
#include <math.h>
#include <stdlib.h>

/* One V-robot per i, one sample per j: U_x (and the power) from the closed form of
   vswim.robots.v.mirror_instantaneous. rpy, want_power and nk are constants in every
   instance the dispatch below inlines (always_inline: left to itself gcc 12 makes a few
   partly specialised clones, 1-4% slower), so each instance is its own specialised loop. */
static inline __attribute__((always_inline)) void kernel(
                          const int rpy, const int want_power, const long nk, long nb, long n,
                          const double *table, double *coef, const double *Phi,
                          const double *rho, const double *delta, const double *eps,
                          const double *cs, const double *sn, double *drift, double *power)
{
    for (long i = 0; i < nb; i++) {
        /* hoisted: eps and k folded into the coefficients, one row of 8 per mode */
        const double e = eps[i];
        const double *c0 = cs + 2 * nk * i, *c1 = c0 + nk;
        const double *s0 = sn + 2 * nk * i, *s1 = s0 + nk;
        for (long k = 0; k < nk; k++) {
            const double kk = (double)(k + 1);
            double *a = coef + 8 * k;
            a[0] = e * c0[k];       a[1] = e * s0[k];        /* l~         */
            a[2] = e * c1[k];       a[3] = e * s1[k];        /* phi~       */
            a[4] = e * kk * s0[k];  a[5] = -e * kk * c0[k];  /* dl~/dtau   */
            a[6] = e * kk * s1[k];  a[7] = -e * kk * c1[k];  /* dphi~/dtau */
        }
        const double r0 = 3.0 / (1.0 + 2.0 * rho[i]), r1 = rho[i] * r0;
        const double d = delta[i], ph = Phi[i];
        /* paper: alpha = beta = -delta R_nu R_mu for the pairs (0, 1), (0, 2) and (1, 2) */
        const double k01 = -2.0 * d * r0 * r1, c12 = -d * r1 * r1, two_r1 = 2.0 * r1;
        /* rpy: alpha = (delta/2)(1 + s/3), beta = (delta/2)(1 - s), s = a2 (R_nu^2 + R_mu^2)/r^2 */
        const double hd = 0.5 * d, a2 = (2.0 * d / 3.0) * (2.0 * d / 3.0);
        const double h01 = a2 * (r0 * r0 + r1 * r1), h12 = a2 * 2.0 * r1 * r1;
        const double g_aa = rpy ? 1.0 / r0 : r0, two_s1 = rpy ? 2.0 / r1 : two_r1;
        double u_sum = 0.0, p_sum = 0.0;
        for (long j = 0; j < n; j++) {
            const double *ct = table + 2 * nk * j, *st = ct + nk;
            double lt = 0.0, pt = 0.0, dl = 0.0, dp = 0.0;
            for (long k = 0; k < nk; k++) {
                const double ck = ct[k], sk = st[k], *a = coef + 8 * k;
                lt += a[0] * ck + a[1] * sk;
                pt += a[2] * ck + a[3] * sk;
                dl += a[4] * ck + a[5] * sk;
                dp += a[6] * ck + a[7] * sk;
            }
            const double l = 1.0 + lt, phi = ph + pt;
            const double c = cos(phi), s = sin(phi);
            /* velocity of sphere 1 relative to sphere 0 (sphere 2 mirrors it) */
            const double u = dl * c - l * s * dp, w = dl * s + l * c * dp;
            const double d01 = fabs(l), m = fabs(l * s); /* |b_1 - b_0|, |b_2 - b_1| / 2 */
            double ux, p = 0.0;
            if (!rpy && !want_power) {
                /* U_x = -(u (g_ab + g_bb) + w g_ac) / (g_aa + 2 g_ab + g_bb), times d01 m */
                const double A = k01 * (1.0 + c * c) * m, C = k01 * c * s * m;
                const double Bb = two_r1 * d01 * m + c12 * d01;
                ux = -(u * (A + Bb) + w * C) / (r0 * d01 * m + 2.0 * A + Bb);
            } else if (!rpy) {
                const double inv01 = 1.0 / d01, inv12 = 1.0 / m;
                const double g_ab = k01 * (1.0 + c * c) * inv01, g_ac = k01 * c * s * inv01;
                const double g_bb = two_r1 + c12 * inv12, g_cc = two_r1 - 2.0 * c12 * inv12;
                ux = -(u * (g_ab + g_bb) + w * g_ac) / (g_aa + 2.0 * g_ab + g_bb);
                const double b = ux + u; /* power = s^T G s with s = (ux, ux + u, w) */
                p = g_aa * ux * ux + 2.0 * ux * (g_ab * b + g_ac * w) + g_bb * b * b
                    + g_cc * w * w;
            } else {
                const double inv01 = 1.0 / d01, inv12 = 0.5 / m;
                const double s01 = h01 * inv01 * inv01, s12 = h12 * inv12 * inv12;
                const double al01 = hd * (1.0 + s01 / 3.0), be01 = hd * (1.0 - s01);
                const double al12 = hd * (1.0 + s12 / 3.0), be12 = hd * (1.0 - s12);
                const double g_ab = 2.0 * (al01 + be01 * c * c) * inv01;
                const double g_ac = 2.0 * be01 * c * s * inv01;
                const double g_bb = two_s1 + 2.0 * al12 * inv12;
                const double g_cc = two_s1 - 2.0 * (al12 + be12) * inv12;
                const double inv_bb = 1.0 / g_bb, inv_cc = 1.0 / g_cc;
                const double pb = g_ab * inv_bb, pc = g_ac * inv_cc;
                const double inv_schur = 1.0 / (g_aa - g_ab * pb - g_ac * pc);
                /* K = D G^-1 D applied to h = (1, 1, 0) and to (0, u, w) */
                const double zh = (1.0 - 2.0 * pb) * inv_schur;
                const double zs = -2.0 * (pb * u + pc * w) * inv_schur;
                const double kh1 = 2.0 * (2.0 - g_ab * zh) * inv_bb;
                const double ks1 = 2.0 * (2.0 * u - g_ab * zs) * inv_bb;
                ux = -(zs + ks1) / (zh + kh1);
                if (want_power) { /* power = s^T K s */
                    const double kh2 = -2.0 * g_ac * zh * inv_cc;
                    const double ks2 = 2.0 * (2.0 * w - g_ac * zs) * inv_cc;
                    p = ux * (ux * zh + zs) + (ux + u) * (ux * kh1 + ks1)
                        + w * (ux * kh2 + ks2);
                }
            }
            u_sum += ux;
            p_sum += p;
        }
        drift[i] = u_sum / (double)n;
        if (want_power) power[i] = p_sum / (double)n;
    }
}

#define CALL(RPY, POW, NK) \
    kernel(RPY, POW, NK, nb, n, table, coef, Phi, rho, delta, eps, cs, sn, drift, power)
#define DISPATCH(RPY, POW)                                   \
    switch (nk) {                                            \
    case 1: CALL(RPY, POW, 1); break;                        \
    case 2: CALL(RPY, POW, 2); break;                        \
    case 4: CALL(RPY, POW, 4); break;                        \
    case 8: CALL(RPY, POW, 8); break;                        \
    default: CALL(RPY, POW, nk); break;                      \
    }

/* Drift (and power, unless power is NULL) of nb V-robots; cs, sn of shape (nb, 2, nk).
   Returns 0, or -1 when out of memory. */
int vswim_limit(int rpy, long nb, long nk, long n, const double *Phi, const double *rho,
                const double *delta, const double *eps, const double *cs, const double *sn,
                double *drift, double *power)
{
    double *table = malloc(sizeof(double) * 2 * (size_t)nk * (size_t)n);
    double *coef = malloc(sizeof(double) * 8 * (size_t)nk);
    if (!table || !coef) { free(table); free(coef); return -1; }
    for (long j = 0; j < n; j++) { /* tau_j and k tau_j rounded as vswim.stroke rounds them */
        const double tau = 2.0 * M_PI * (double)j / (double)n;
        for (long k = 0; k < nk; k++) {
            const double kt = tau * (double)(k + 1);
            table[2 * nk * j + k] = cos(kt);
            table[2 * nk * j + nk + k] = sin(kt);
        }
    }
    if (!rpy && !power) { DISPATCH(0, 0) }
    else if (!rpy) { DISPATCH(0, 1) }
    else if (!power) { DISPATCH(1, 0) }
    else { DISPATCH(1, 1) }
    free(table);
    free(coef);
    return 0;
}
"""

_c_lib: ctypes.CDLL | None = None
_c_error: str | None = None


def c_compiler() -> str | None:
    """The C compiler: ``$CC``, else the first of ``cc``, ``gcc``, ``clang`` on the path."""
    env = os.environ.get("CC")
    if env and shutil.which(env):
        return shutil.which(env)
    for name in ("cc", "gcc", "clang"):
        path = shutil.which(name)
        if path:
            return path
    return None


def _load_c() -> ctypes.CDLL | None:
    """Compile :data:`C_SOURCE` once per process into a temporary directory and load it."""
    global _c_lib, _c_error
    if _c_lib is not None or _c_error is not None:
        return _c_lib
    cc = c_compiler()
    if cc is None:
        _c_error = "no C compiler found (cc, gcc, clang or $CC)"
        return None
    build = Path(tempfile.mkdtemp(prefix="vswim-limit-"))
    atexit.register(shutil.rmtree, build, ignore_errors=True)
    src, lib = build / "limit.c", build / "limit.so"
    src.write_text(C_SOURCE)
    proc = subprocess.run([cc, *C_FLAGS, "-o", str(lib), str(src), "-lm"],
                          capture_output=True, text=True)  # fmt: skip
    if proc.returncode != 0:
        _c_error = f"{cc} {' '.join(C_FLAGS)} failed: {proc.stderr.strip()[:500]}"
        return None
    dll = ctypes.CDLL(str(lib))
    dll.vswim_limit.restype = ctypes.c_int
    dll.vswim_limit.argtypes = [ctypes.c_int, ctypes.c_long, ctypes.c_long, ctypes.c_long]
    dll.vswim_limit.argtypes += [ctypes.c_void_p] * 8
    _c_lib = dll
    return dll


def c_available() -> bool:
    """Whether the C limit compiles and loads here (compiling it on the first call)."""
    return _load_c() is not None


def c_status() -> str:
    """How the C limit was built (compiler, version line, flags), or why there is none."""
    if _load_c() is None:
        return f"unavailable: {_c_error}"
    cc = c_compiler()
    try:
        version = subprocess.run([cc, "--version"], capture_output=True, text=True).stdout
        version = version.splitlines()[0] if version else ""
    except OSError:
        version = ""
    return f"{version or cc} {' '.join(C_FLAGS)}, one thread"


def simulate_c(Phi, rho, delta, eps, cos, sin, *, hydro="paper", samples=64, power=True):
    """Drift and power (``None`` if ``power`` is false) of ``B`` V-robots under ``paper`` or
    ``rpy`` from the C loop (see the module doc). Compiles on the first call; raises
    ``RuntimeError`` if there is no C compiler (:func:`c_status` says why)."""
    if hydro not in ("paper", "rpy"):
        raise ValueError(f"the C baseline has no model {hydro!r}; use 'paper' or 'rpy'")
    lib = _load_c()
    if lib is None:
        raise RuntimeError(f"simulate_c: {_c_error}")
    args = [np.ascontiguousarray(x, dtype=np.float64) for x in (Phi, rho, delta, eps, cos, sin)]
    n_batch, _, modes = args[4].shape
    drift = np.empty(n_batch)
    out = np.empty(n_batch) if power else None
    rc = lib.vswim_limit(int(hydro == "rpy"), n_batch, modes, samples,
                         *(a.ctypes.data for a in args), drift.ctypes.data,
                         None if out is None else out.ctypes.data)  # fmt: skip
    if rc != 0:
        raise MemoryError("simulate_c: out of memory for the Fourier table")
    return drift, out
