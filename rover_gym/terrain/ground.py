"""The ground under a rover on a height field (beyond the paper, which drives on planes;
docs/model.md "Height fields"): the least-squares plane through its wheels' contact points,
its slope and the direction it rises towards, the rover's heading measured from that
plane's contour line, and the push of the wheels' own contact patches where they tilt
from it. Compiled scalar functions, for the env step to call once a rover and period (the
plane and the push) and at every RK4 stage (the heading and the push in body axes); the
feasibility certificate takes the plane at every point of a path."""

from __future__ import annotations

import math

from numba import njit

from .. import _jit
from .._jit import JIT_OPTIONS
from .._vmath import atan, sincos
from .heightfield import surface

__all__ = ["local_ground", "ground_and_tilt", "patch_push", "heading_on_ground"]


@njit(**JIT_OPTIONS, inline="always")
def heading_on_ground(sin_psi, cos_psi, fall_cos, fall_sin):
    """``(sin, cos)`` of the heading psi measured from the ground's contour line, psi +
    (pi/2 - phi) with ``fall_cos``, ``fall_sin`` of :func:`local_ground`; psi's own sine and
    cosine, unchanged to the bit, where the ground rises along +y (1 and 0)."""
    if fall_sin == 0.0 and fall_cos == 1.0:
        return sin_psi, cos_psi
    return (sin_psi * fall_cos + cos_psi * fall_sin, cos_psi * fall_cos - sin_psi * fall_sin)


@njit(**JIT_OPTIONS, inline="always")
def patch_push(sum_x, sum_y, sum_n, t_c, t_r, m_s, m_c, sin_h, cos_h):
    """The body force sums ``sum_x``, ``sum_y`` (N) and yaw moment ``sum_n`` (N m) with the
    push of the wheels' patches ``t_c, t_r, m_s, m_c`` of :func:`ground_and_tilt` added,
    at the heading whose sine and cosine from the ground's contour line are ``sin_h``,
    ``cos_h`` (:func:`heading_on_ground`): body x = cos h e_c + sin h e_r and body y =
    -sin h e_c + cos h e_r, e_r up the fall line."""
    return (
        sum_x + t_c * cos_h + t_r * sin_h,
        sum_y - t_c * sin_h + t_r * cos_h,
        sum_n + m_c * cos_h - m_s * sin_h,
    )


@njit(**JIT_OPTIONS)
def local_ground(heights, x0, y0, cell, X, Y, psi, wheel_x, wheel_y):
    """``(slope, fall_cos, fall_sin, off_map)`` of the ground under a rover at ``(X, Y)``
    heading ``psi`` (m, rad) with its wheels at ``wheel_x``, ``wheel_y`` (m, body axes),
    on the height field ``heights`` (first node ``(x0, y0)``, cell size ``cell``): the
    least-squares plane through the wheels' contact points (their heights by
    :func:`surface`), z = c + g_x x + g_y y; its slope atan|g| (rad); the cosine and sine of
    pi/2 - phi, phi = atan2(g_y, g_x) the direction it rises towards, which turn the
    rover's heading into its heading from the plane's contour line (1 and 0 where the plane
    rises along +y, as the sloped envs' does, or is level); and whether a contact point
    lies off the map (its height then taken at the nearest edge). The wheels must not all
    lie on one line (two axles or two sides do not). :func:`ground_and_tilt` without the
    wheels' own patches."""
    return ground_and_tilt(heights, x0, y0, cell, X, Y, psi, wheel_x, wheel_y, wheel_x[:0])[:4]


@njit(**JIT_OPTIONS)
def ground_and_tilt(heights, x0, y0, cell, X, Y, psi, wheel_x, wheel_y, loads):
    """:func:`local_ground`, and with the wheels' flat-ground loads ``loads`` (N, one a
    wheel; empty: none) the push of the wheels' own contact patches where they tilt from
    that plane: ``(slope, fall_cos, fall_sin, off_map, t_c, t_r, m_s, m_c)``.

    Wheel w's patch has the normal of the height field under it, gradient G_w; it departs
    from the plane's by d_w = G_w - g. Each wheel presses on the ground with its load
    F_w = f_w cos(slope) normal to the plane (the env's load model, f_w the flat-ground
    load), so its patch pushes back along the patch's normal, whose component in the plane
    per unit of F_w is, to first order in d_w (docs/model.md, "Height fields"),

        a_c = -cos(slope) d_w . e_c,    a_r = -cos^2(slope) d_w . e_phi,

    along the plane's contour line e_c = (sin phi, -cos phi) and up its fall line (the
    horizontal e_phi = (cos phi, sin phi) taken up the plane), with phi the direction the
    plane rises towards. The sums over the wheels, linear in d_w and so gathered in the
    plane's own pass over the wheels: t_c = sum F_w a_c, t_r = sum F_w a_r (N), and the
    moments' parts m_s = sum F_w (x_w a_c + y_w a_r), m_c = sum F_w (x_w a_r - y_w a_c)
    (N m, wheel positions in body axes). With the heading h from the contour line, the body
    force is (t_c cos h + t_r sin h, -t_c sin h + t_r cos h) and the yaw moment
    m_c cos h - m_s sin h. On a plane every d_w is zero and so are they."""
    ny, nx = heights.shape
    x_max, y_max = x0 + (nx - 1) * cell, y0 + (ny - 1) * cell
    s, c = sincos(psi)  # the package's own sin, cos and atan: the same bits in any batch
    n = wheel_x.shape[0]
    tilt = loads.shape[0] == n
    # one pass, no arrays (this runs in the step, once a rover and period): the moments of
    # the contact points about the rover's position and the first wheel's height, small
    # numbers whose centred sums lose nothing to cancellation
    off_map = False
    z_ref = 0.0
    sx = sy = sz = sxx = sxy = syy = sxz = syz = 0.0
    # the load-weighted sums of the patches' gradients: f, f x, f y, f G, f x G, f y G
    f_sum = fx_sum = fy_sum = 0.0
    gx_sum = gy_sum = xgx_sum = xgy_sum = ygx_sum = ygy_sum = 0.0
    for k in range(n):
        dx = wheel_x[k] * c - wheel_y[k] * s
        dy = wheel_x[k] * s + wheel_y[k] * c
        px, py = X + dx, Y + dy
        off_map = off_map or not (x0 <= px <= x_max and y0 <= py <= y_max)
        z, dzdx, dzdy = surface(heights, x0, y0, cell, px, py)
        if k == 0:
            z_ref = z
        dz = z - z_ref
        sx += dx
        sy += dy
        sz += dz
        sxx += dx * dx
        sxy += dx * dy
        syy += dy * dy
        sxz += dx * dz
        syz += dy * dz
        if tilt:
            f = loads[k]
            f_sum += f
            fx_sum += f * wheel_x[k]
            fy_sum += f * wheel_y[k]
            gx_sum += f * dzdx
            gy_sum += f * dzdy
            xgx_sum += f * wheel_x[k] * dzdx
            xgy_sum += f * wheel_x[k] * dzdy
            ygx_sum += f * wheel_y[k] * dzdx
            ygy_sum += f * wheel_y[k] * dzdy
    sxx -= sx * sx / n
    sxy -= sx * sy / n
    syy -= sy * sy / n
    sxz -= sx * sz / n
    syz -= sy * sz / n
    det = sxx * syy - sxy * sxy
    gx = (syy * sxz - sxy * syz) / det
    gy = (sxx * syz - sxy * sxz) / det
    grade = math.sqrt(gx * gx + gy * gy)
    if grade == 0.0:
        slope, fall_cos, fall_sin = 0.0, 1.0, 0.0
    else:
        slope, fall_cos, fall_sin = atan(grade), gy / grade, gx / grade
    if not tilt:
        return slope, fall_cos, fall_sin, off_map, 0.0, 0.0, 0.0, 0.0
    # sum f d, sum f x d, sum f y d along e_c = (fall_cos, -fall_sin) and the horizontal
    # e_phi = (fall_sin, fall_cos); cos^2(slope) = 1 / (1 + |g|^2)
    cos2 = 1.0 / (1.0 + grade * grade)
    cos1 = math.sqrt(cos2)
    dx_sum, dy_sum = gx_sum - gx * f_sum, gy_sum - gy * f_sum
    xdx, xdy = xgx_sum - gx * fx_sum, xgy_sum - gy * fx_sum
    ydx, ydy = ygx_sum - gx * fy_sum, ygy_sum - gy * fy_sum
    p = dx_sum * fall_cos - dy_sum * fall_sin
    q = dx_sum * fall_sin + dy_sum * fall_cos
    xp, xq = xdx * fall_cos - xdy * fall_sin, xdx * fall_sin + xdy * fall_cos
    yp, yq = ydx * fall_cos - ydy * fall_sin, ydx * fall_sin + ydy * fall_cos
    # F_w = f_w cos(slope): one more cos(slope) on each sum
    t_c = -cos2 * p
    t_r = -cos2 * cos1 * q
    m_s = -cos2 * xp - cos2 * cos1 * yq
    m_c = -cos2 * cos1 * xq + cos2 * yp
    return slope, fall_cos, fall_sin, off_map, t_c, t_r, m_s, m_c


@njit(cache=True)
def _compiled_fingerprint():
    return _jit.FINGERPRINT


_jit.check_cache(globals(), _compiled_fingerprint)
