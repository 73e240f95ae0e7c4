"""Height fields: the ground's height on a regular grid, with smooth heights and gradients
between the nodes (beyond the paper, which drives on planes; docs/model.md "Height
fields").

A :class:`HeightField` holds heights ``z[i, j]`` (m) at the nodes ``x = x_0 + j c``,
``y = y_0 + i c`` of a grid of cell size ``c`` (m): the first array index runs along y,
the second along x, as an image's rows and columns do (an image's first row is the map's
top, largest y: :meth:`HeightField.from_file` flips it). Between the nodes the height is
the bicubic convolution of Keys (R. G. Keys, "Cubic convolution interpolation for digital
image processing", IEEE Trans. ASSP 29(6), 1981: its kernel with a = -1/2, the
Catmull-Rom spline): per axis, with f the position in the cell and z_{-1}..z_2 the four
nearest nodes,

    z(f) = sum_k w_k(f) z_k,                                   (Keys 1981, a = -1/2)
    w_-1 = (-f + 2f^2 - f^3) / 2,  w_0 = (2 - 5f^2 + 3f^3) / 2,
    w_1 = (f + 4f^2 - 3f^3) / 2,   w_2 = (-f^2 + f^3) / 2,

and its tensor product over x and y. It passes through every node, its gradient is
continuous across the cells' edges, and it reproduces every height field that is a
quadratic in x and y exactly inside the grid (as Keys shows); at the map's edges the node
beyond is continued linearly, z_{-1} = 2 z_0 - z_1 (Keys' boundary condition, 3 z_0 - 3 z_1
+ z_2, keeps quadratics there too but lets a noisy edge overshoot), which keeps planes
exact up to the edge. The gradient is the same sum with the weights' derivatives.

The interpolation is written once, as the compiled scalar function :func:`surface`, for
the env step to call wheel by wheel; :meth:`HeightField.height`,
:meth:`HeightField.gradient` and :meth:`HeightField.normal` map it over arrays.
"""

from __future__ import annotations

import math
import os

import numpy as np
from numba import njit

from .. import _jit
from .._jit import JIT_OPTIONS, flat_broadcast

__all__ = ["HeightField", "surface"]


@njit(**JIT_OPTIONS, inline="always")
def _weights(f):
    """The four weights of Keys' cubic convolution (a = -1/2) at the position f in [0, 1]
    of its cell, and their derivatives in f."""
    f2 = f * f
    f3 = f2 * f
    return (
        0.5 * (-f + 2.0 * f2 - f3),
        0.5 * (2.0 - 5.0 * f2 + 3.0 * f3),
        0.5 * (f + 4.0 * f2 - 3.0 * f3),
        0.5 * (-f2 + f3),
        0.5 * (-1.0 + 4.0 * f - 3.0 * f2),
        0.5 * (-10.0 * f + 9.0 * f2),
        0.5 * (1.0 + 8.0 * f - 9.0 * f2),
        0.5 * (-2.0 * f + 3.0 * f2),
    )


@njit(**JIT_OPTIONS, inline="always")
def _cell(t, n):
    """``(index, fraction)`` of the grid coordinate t on an axis of n nodes, clamped to the
    axis: the cell's first node in 0..n-2 and the position in it in [0, 1]."""
    t = min(max(t, 0.0), n - 1.0)
    i = min(int(math.floor(t)), n - 2)
    return i, t - i


@njit(**JIT_OPTIONS, inline="always")
def _row_node(heights, i, j):
    """The height at node (i, j) of row i, continued linearly one node past the row's
    ends (z_-1 = 2 z_0 - z_1)."""
    nx = heights.shape[1]
    if j < 0:
        return 2.0 * heights[i, 0] - heights[i, 1]
    if j >= nx:
        return 2.0 * heights[i, nx - 1] - heights[i, nx - 2]
    return heights[i, j]


@njit(**JIT_OPTIONS, inline="always")
def _node(heights, i, j):
    """The height at node (i, j), continued linearly one node past each edge of the grid
    (z_-1 = 2 z_0 - z_1 along each axis, and along both at a corner)."""
    ny = heights.shape[0]
    if i < 0:
        return 2.0 * _row_node(heights, 0, j) - _row_node(heights, 1, j)
    if i >= ny:
        return 2.0 * _row_node(heights, ny - 1, j) - _row_node(heights, ny - 2, j)
    return _row_node(heights, i, j)


@njit(**JIT_OPTIONS)
def surface(heights, x0, y0, cell, x, y):
    """``(z, dz/dx, dz/dy)`` of the height field ``heights`` (ny, nx) (m) with its first
    node at ``(x0, y0)`` and cell size ``cell`` (m), at the point ``(x, y)`` (m): Keys'
    bicubic convolution (see the module; compiled scalar form). A point off the map is
    taken at the nearest point of its edge."""
    ny, nx = heights.shape
    i, fy = _cell((y - y0) / cell, ny)
    j, fx = _cell((x - x0) / cell, nx)
    wx = _weights(fx)
    wy = _weights(fy)
    z = 0.0
    dzdx = 0.0
    dzdy = 0.0
    for a in range(4):
        row = 0.0
        row_dx = 0.0
        for b in range(4):
            h = _node(heights, i - 1 + a, j - 1 + b)
            row += wx[b] * h
            row_dx += wx[4 + b] * h
        z += wy[a] * row
        dzdx += wy[a] * row_dx
        dzdy += wy[4 + a] * row
    return z, dzdx / cell, dzdy / cell


@njit(**JIT_OPTIONS)
def _surface_loop(heights, x0, y0, cell, x, y, out):
    for n in range(out.shape[0]):
        out[n, 0], out[n, 1], out[n, 2] = surface(
            heights, x0, y0, cell, x[n % x.size], y[n % y.size]
        )


def finite_number(name: str, value) -> float:
    """``value`` as a float, or ValueError naming ``name`` where it is not a finite real
    number (a bool is not one); the terrain package's one check of its numbers."""
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, float, np.number)):
        raise ValueError(f"{name} must be a number, got {value!r}")
    value = float(value)
    if not math.isfinite(value):
        raise ValueError(f"{name} must be finite, got {value!r}")
    return value


def whole_number(name: str, value, low: int) -> int:
    """``value`` as an int, or ValueError naming ``name`` where it is not an integer (a bool
    is not one) of at least ``low``."""
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < low:
        raise ValueError(f"{name} must be an integer of at least {low}, got {value!r}")
    return int(value)


def height_field_or_none(value):
    """``value`` where it is a :class:`HeightField` or None (the ``height_field`` argument
    of the envs and the certificate), else ValueError naming its type."""
    if value is not None and not isinstance(value, HeightField):
        raise ValueError(
            f"height_field must be a rover_gym.terrain.HeightField or None, got "
            f"{type(value).__name__}"
        )
    return value


class HeightField:
    """The ground's height on a regular grid (see the module).

    Args:
        heights: array (ny, nx) of heights (m), at least 2 x 2, all finite; row i is at
            ``y = origin[1] + i cell_size``, column j at ``x = origin[0] + j cell_size``.
            Copied once into a read-only float64 array that every rover then shares.
        cell_size: the grid's spacing c (m), positive.
        origin: ``(x_0, y_0)`` (m), where node (0, 0) lies.

    Attributes:
        heights: the read-only (ny, nx) array (m).
        cell_size: c (m).
        origin: (x_0, y_0) (m).
    """

    __slots__ = ("heights", "cell_size", "origin")

    def __init__(self, heights, cell_size: float, origin=(0.0, 0.0)):
        z = np.asarray(heights)
        if z.dtype == object or not (
            np.issubdtype(z.dtype, np.number) and not np.issubdtype(z.dtype, np.complexfloating)
        ):
            raise ValueError(f"heights must be an array of real numbers, got dtype {z.dtype}")
        if z.ndim != 2:
            raise ValueError(f"heights must be a 2-D array (ny, nx), got shape {z.shape}")
        if z.shape[0] < 2 or z.shape[1] < 2:
            raise ValueError(f"heights must be a grid of at least 2 x 2 nodes, got {z.shape}")
        z = np.array(z, dtype=np.float64, order="C")  # the one copy, shared by every rover
        bad = np.argwhere(~np.isfinite(z))
        if bad.size:
            i, j = (int(k) for k in bad[0])
            raise ValueError(
                f"heights must be finite: {len(bad)} node(s) are not, the first at "
                f"[{i}, {j}] ({z[i, j]!r})"
            )
        size = finite_number("cell_size", cell_size)
        if size <= 0.0:
            raise ValueError(f"cell_size must be positive (m), got {cell_size!r}")
        if np.ndim(origin) != 1 or len(origin) != 2:
            raise ValueError(f"origin must be (x_0, y_0) in metres, got {origin!r}")
        z.setflags(write=False)
        self.heights = z
        self.cell_size = size
        self.origin = (
            finite_number("origin[0]", origin[0]),
            finite_number("origin[1]", origin[1]),
        )

    # ------------------------------------------------------------------ construction

    @classmethod
    def plane(cls, slope: float, size, cell_size: float = 1.0, heading: float = 0.0,
              origin=(0.0, 0.0)) -> HeightField:  # fmt: skip
        """A plane rising at ``slope`` (rad, |slope| < 90 degrees) towards ``heading``
        (rad, from the x axis), height 0 at ``origin``, on a grid covering ``size`` =
        (width along x, depth along y) (m) from ``origin`` at ``cell_size`` (m)."""
        slope, heading = finite_number("slope", slope), finite_number("heading", heading)
        if not abs(slope) < math.pi / 2:
            raise ValueError(f"slope must lie within (-90, 90) degrees, got {slope!r} rad")
        cell_size = finite_number("cell_size", cell_size)
        if cell_size <= 0.0:
            raise ValueError(f"cell_size must be positive (m), got {cell_size!r}")
        if np.ndim(size) != 1 or len(size) != 2:
            raise ValueError(f"size must be (width, depth) in metres, got {size!r}")
        width, depth = (finite_number("size", s) for s in size)
        nx = max(int(math.ceil(width / cell_size)) + 1, 2)
        ny = max(int(math.ceil(depth / cell_size)) + 1, 2)
        grade = math.tan(slope)
        x = np.arange(nx) * cell_size
        y = np.arange(ny) * cell_size
        heights = grade * (math.cos(heading) * x[None, :] + math.sin(heading) * y[:, None])
        return cls(heights, cell_size, origin)

    @classmethod
    def from_file(cls, path, cell_size: float, origin=(0.0, 0.0), height_range=None,
                  delimiter: str = ",") -> HeightField:  # fmt: skip
        """A height field read from ``path``: a ``.npy`` array or a ``.csv`` text grid (the
        heights in metres, first row at the smallest y, ``delimiter`` between columns), or
        a grey-scale image (``.png``, ``.tif``, ``.jpg``, ...; colour is converted to its
        luminance), whose pixel values from black to white map linearly onto
        ``height_range`` = (lowest, highest) (m; required for an image) and whose first row
        is the map's top (largest y)."""
        path = os.fspath(path)
        ext = os.path.splitext(path)[1].lower()
        if not os.path.isfile(path):
            raise ValueError(f"no height-field file at {path!r}")
        if ext == ".npy":
            heights = np.load(path, allow_pickle=False)
            _no_range(height_range, ext)
        elif ext in (".csv", ".txt"):
            heights = np.loadtxt(path, delimiter=delimiter, ndmin=2)
            _no_range(height_range, ext)
        else:
            heights = _image_heights(path, height_range)
        return cls(heights, cell_size, origin)

    # ------------------------------------------------------------------ geometry

    @property
    def shape(self) -> tuple[int, int]:
        """(ny, nx): the number of nodes along y and x."""
        return self.heights.shape

    @property
    def extent(self) -> tuple[float, float, float, float]:
        """(x_min, x_max, y_min, y_max) (m) of the map."""
        (x0, y0), c = self.origin, self.cell_size
        ny, nx = self.heights.shape
        return x0, x0 + (nx - 1) * c, y0, y0 + (ny - 1) * c

    def contains(self, x, y) -> np.ndarray:
        """Whether each point (x, y) (m; broadcast) lies on the map, edges included."""
        x_min, x_max, y_min, y_max = self.extent
        x, y = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
        return (x >= x_min) & (x <= x_max) & (y >= y_min) & (y <= y_max)

    def _evaluate(self, x, y) -> tuple[tuple, np.ndarray]:
        shape, (xs, ys) = flat_broadcast(x, y)
        if not (np.all(np.isfinite(xs)) and np.all(np.isfinite(ys))):
            raise ValueError("points must be finite")
        outside = ~self.contains(xs, ys)
        if np.any(outside):
            k = int(np.argmax(outside))
            px, py = xs[k % xs.size], ys[k % ys.size]
            raise ValueError(
                f"{int(np.count_nonzero(outside))} point(s) lie off the map, the first at "
                f"({px:.6g}, {py:.6g}) m; the map spans x {self.extent[0]:.6g}..."
                f"{self.extent[1]:.6g}, y {self.extent[2]:.6g}...{self.extent[3]:.6g} m "
                "(HeightField.contains tells)"
            )
        out = np.empty((math.prod(shape), 3))
        x0, y0 = self.origin
        _surface_loop(self.heights, x0, y0, self.cell_size, xs, ys, out)
        return shape, out

    def height(self, x, y):
        """The height z (m) at the points (x, y) (m; broadcast, on the map)."""
        shape, out = self._evaluate(x, y)
        return out[:, 0].reshape(shape)[()]

    def gradient(self, x, y):
        """``(dz/dx, dz/dy)`` (-) at the points (x, y) (m; broadcast, on the map)."""
        shape, out = self._evaluate(x, y)
        return out[:, 1].reshape(shape)[()], out[:, 2].reshape(shape)[()]

    def normal(self, x, y) -> np.ndarray:
        """The ground's upward unit normal (-dz/dx, -dz/dy, 1) / sqrt(1 + |grad z|^2) at
        the points (x, y) (m; broadcast, on the map): array (..., 3)."""
        shape, out = self._evaluate(x, y)
        n = np.stack([-out[:, 1], -out[:, 2], np.ones(len(out))], axis=-1)
        n /= np.linalg.norm(n, axis=-1, keepdims=True)
        return n.reshape(*shape, 3)

    def __repr__(self) -> str:
        ny, nx = self.heights.shape
        return (
            f"HeightField({ny} x {nx} nodes, cell {self.cell_size:g} m, origin "
            f"({self.origin[0]:g}, {self.origin[1]:g}) m, heights "
            f"{float(self.heights.min()):.4g}..{float(self.heights.max()):.4g} m)"
        )

    def __getstate__(self):
        return {name: getattr(self, name) for name in self.__slots__}

    def __setstate__(self, state):
        heights = np.array(state["heights"], dtype=np.float64)
        heights.setflags(write=False)
        self.heights, self.cell_size, self.origin = heights, state["cell_size"], state["origin"]


def _no_range(height_range, ext: str) -> None:
    if height_range is not None:
        raise ValueError(f"height_range applies to images; a {ext} file holds heights in metres")


def _image_heights(path: str, height_range) -> np.ndarray:
    """The heights of a grey-scale image (see :meth:`HeightField.from_file`), flipped so
    that row 0 is the map's bottom."""
    if height_range is None or np.ndim(height_range) != 1 or len(height_range) != 2:
        raise ValueError(
            "an image needs height_range=(lowest, highest) in metres: the heights of its "
            f"black and white pixels, got {height_range!r}"
        )
    low = finite_number("height_range[0]", height_range[0])
    high = finite_number("height_range[1]", height_range[1])
    if not high > low:
        raise ValueError(f"height_range must rise, (lowest, highest), got {height_range!r}")
    from PIL import Image, UnidentifiedImageError  # Pillow comes with matplotlib

    try:
        with Image.open(path) as image:
            mode = image.mode
            if mode == "F":
                raise ValueError(
                    f"{path!r} is a floating-point image; save its heights in metres as a "
                    ".npy file instead"
                )
            if mode.startswith("I"):  # 16-bit grey (Pillow opens some as 32-bit "I")
                pixels, top = np.asarray(image, dtype=np.float64), 65535.0
                if pixels.min() < 0.0 or pixels.max() > top:
                    raise ValueError(f"{path!r}: integer pixels outside 0..65535")
            else:  # 8-bit grey, or colour taken as its luminance
                pixels, top = np.asarray(image.convert("L"), dtype=np.float64), 255.0
    except UnidentifiedImageError as err:
        raise ValueError(f"{path!r} is not an image Pillow reads, nor a .npy or .csv file") from err
    return low + (high - low) * pixels[::-1] / top


@njit(cache=True)
def _compiled_fingerprint():
    return _jit.FINGERPRINT


_jit.check_cache(globals(), _compiled_fingerprint)
