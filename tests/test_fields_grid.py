"""Bilinear sampling of field grids (numpy reference): exact on nodes, linear between, clamped outside."""

from __future__ import annotations

import numpy as np
import pytest

from navsim.fields.grid import FieldGrid, FieldSet


def _random_grid(rng: np.random.Generator, nx: int = 7, ny: int = 5, name: str = "g") -> FieldGrid:
    return FieldGrid(100.0, -250.0, 40.0, 25.0, rng.normal(size=(ny, nx, 2)), name=name)


def _nodes(grid: FieldGrid) -> tuple[np.ndarray, np.ndarray]:
    return np.meshgrid(grid.x0 + grid.dx * np.arange(grid.nx), grid.y0 + grid.dy * np.arange(grid.ny))


def test_exact_on_nodes() -> None:
    grid = _random_grid(np.random.default_rng(1))
    fs = FieldSet([grid])
    x, y = _nodes(grid)
    value, _ = fs.sample_numpy(np.zeros(x.shape, dtype=np.int64), x, y)
    np.testing.assert_allclose(value, grid.values, rtol=0, atol=1e-12)


def test_linear_between_nodes_along_each_axis() -> None:
    grid = _random_grid(np.random.default_rng(2))
    fs = FieldSet([grid])
    f = np.linspace(0.0, 1.0, 11)
    i, j = 3, 2
    # Along x at a node row, then along y at a node column.
    ids = np.zeros(f.shape, np.int64)
    vx, _ = fs.sample_numpy(ids, grid.x0 + (i + f) * grid.dx, grid.y0 + j * grid.dy + 0 * f)
    expect_x = (1 - f)[:, None] * grid.values[j, i] + f[:, None] * grid.values[j, i + 1]
    np.testing.assert_allclose(vx, expect_x, rtol=0, atol=1e-12)
    vy, _ = fs.sample_numpy(ids, grid.x0 + i * grid.dx + 0 * f, grid.y0 + (j + f) * grid.dy)
    expect_y = (1 - f)[:, None] * grid.values[j, i] + f[:, None] * grid.values[j + 1, i]
    np.testing.assert_allclose(vy, expect_y, rtol=0, atol=1e-12)


def test_bilinear_field_reproduced_with_its_gradient() -> None:
    """A field bilinear in (x, y) is interpolated exactly everywhere inside the grid."""
    grid0 = _random_grid(np.random.default_rng(3))
    x, y = _nodes(grid0)

    def field(px: np.ndarray, py: np.ndarray) -> np.ndarray:
        return np.stack([0.3 + 0.002 * px - 0.001 * py, -0.1 + 0.0005 * py + 1e-6 * px * py], axis=-1)

    grid = FieldGrid(grid0.x0, grid0.y0, grid0.dx, grid0.dy, field(x, y))
    rng = np.random.default_rng(4)
    xmin, xmax, ymin, ymax = grid.extent
    px = rng.uniform(xmin, xmax, 200)
    py = rng.uniform(ymin, ymax, 200)
    value, grad = FieldSet([grid]).sample_numpy(np.zeros(200, np.int64), px, py)
    np.testing.assert_allclose(value, field(px, py), rtol=0, atol=1e-12)
    np.testing.assert_allclose(grad[:, 0, 0], 0.002, atol=1e-12)
    np.testing.assert_allclose(grad[:, 0, 1], -0.001, atol=1e-12)
    np.testing.assert_allclose(grad[:, 1, 0], 1e-6 * py, atol=1e-12)
    np.testing.assert_allclose(grad[:, 1, 1], 0.0005 + 1e-6 * px, atol=1e-12)


def test_clamped_to_edge_outside_extent() -> None:
    grid = _random_grid(np.random.default_rng(5))
    xmin, xmax, ymin, ymax = grid.extent
    value = grid.sample(np.array([xmin - 500.0, xmax + 500.0]), np.array([ymin - 10.0, ymax + 10.0]))
    np.testing.assert_allclose(value[0], grid.values[0, 0], atol=1e-12)
    np.testing.assert_allclose(value[1], grid.values[-1, -1], atol=1e-12)


def test_mixed_fields_in_one_set() -> None:
    rng = np.random.default_rng(6)
    a = _random_grid(rng, 7, 5, "a")
    b = _random_grid(rng, 3, 9, "b")
    u = FieldGrid.uniform(0.5, -0.25, name="u")
    fs = FieldSet([a, b, u])
    ids = np.array([0, 1, 2])
    px = np.array([a.x0 + 2 * a.dx, b.x0 + b.dx, 1e6])
    py = np.array([a.y0 + 3 * a.dy, b.y0 + 8 * b.dy, -1e6])
    value, grad = fs.sample_numpy(ids, px, py)
    np.testing.assert_allclose(value[0], a.values[3, 2], atol=1e-12)
    np.testing.assert_allclose(value[1], b.values[8, 1], atol=1e-12)
    np.testing.assert_allclose(value[2], [0.5, -0.25], atol=1e-12)
    np.testing.assert_array_equal(grad[2], 0.0)
    assert fs.index_of("b") == 1


@pytest.mark.parametrize("shape", [(2, 2), (2, 2, 3), (0, 2, 2)])
def test_bad_values_shape_rejected(shape: tuple[int, ...]) -> None:
    with pytest.raises(ValueError, match="shape"):
        FieldGrid(0.0, 0.0, 1.0, 1.0, np.zeros(shape))
