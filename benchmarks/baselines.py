"""Baselines for the V-robot simulation: what a user would write instead of vswim.

* :func:`simulate_numpy`: the natural vectorised NumPy version, batched over ``B`` robots and
  strokes and ``N`` samples. It builds the ``6 x 6`` resistance of every sample with
  broadcasting (``paper``: directly; ``rpy``: ``np.linalg.inv`` of the mobility), forms
  ``T^T R T`` and solves the ``3 x 3`` rigid-body system with ``np.linalg.solve``: the same
  physics as :func:`vswim.dynamics.instantaneous`.
* :func:`simulate_numba`: the practical compiled limit for the symmetric V-robot under
  ``paper``. By the mirror symmetry of the robot and its stroke only ``U_x`` is unknown, and
  with ``F = -R v`` the x-component of the total force is linear in ``U_x``; the loop solves it
  per sample in scalar arithmetic over the three spheres and the pair tensors
  ``S = (I + n n^T) / r`` (no matrices), single-threaded.

Both take arrays ``Phi, rho, delta, eps`` of shape ``(B,)`` and Fourier coefficients
``cos, sin`` of shape ``(B, 2, K)`` (rows ``l~``, ``phi~``; see :mod:`vswim.stroke`) and return
the period means ``(drift, power)``, each of shape ``(B,)``. Only NumPy (and numba) here: no JAX.
"""

from __future__ import annotations

import numpy as np

__all__ = ["numba_available", "simulate_numba", "simulate_numpy"]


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
                p += 2.0 * c12 * (
                    w1x * (g_xx * w2x + g_xy * w2y) + w1y * (g_xy * w2x + g_yy * w2y)
                )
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
