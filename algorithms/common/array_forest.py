"""Regression trees as plain arrays: a checkpoint format for fitted forests, and a numpy predictor for it.

A fitted scikit-learn regression tree is, for prediction, five arrays of its ``tree_`` (one entry per node):
``children_left`` / ``children_right`` (-1 at a leaf), ``feature``, ``threshold`` and ``value[:, 0, 0]`` (the
leaf means), plus ``missing_go_to_left`` (where a NaN goes) and the input width ``n_features``.
:meth:`ArrayForest.from_sklearn` copies them out of an ``ExtraTreesRegressor`` / ``RandomForestRegressor``,
:meth:`ArrayForest.state` gives them as a dict of numpy arrays (which the checkpoint codec stores as tensors)
and :meth:`ArrayForest.from_state` rebuilds a predictor from such a dict, checking it first: consistent lengths,
feature indices in range, and every child numbered after its parent (scikit-learn numbers nodes in creation
order), so a crafted file cannot make the descent loop or index out of range.

Prediction repeats scikit-learn's ``Tree.apply`` exactly: the input is cast to float32 (the trees' input
type), a NaN follows ``missing_go_to_left``, otherwise ``x[feature] <= threshold`` (float32 compared in
float64) goes left. Every row of every tree descends at once, level by level (one vectorised step per depth
level, not per row), so the results are bit-identical to the scikit-learn trees', and the forest's mean sums
the trees in order, as ``algorithms.fqi._predict`` does.
"""

from __future__ import annotations

from typing import Any

import numpy as np

LEAF = -1
#: rows x trees descended together (bounds the temporary index arrays to a few tens of MB)
_MAX_ELEMENTS = 1 << 21
_INT_KEYS = ("children_left", "children_right", "feature")


class ArrayTree:
    """One regression tree; ``predict(x, check_input=False)`` has the signature of scikit-learn's trees."""

    def __init__(self, children_left, children_right, feature, threshold, value, n_features: int,
                 missing_go_to_left=None):
        left = _int_array(children_left, "children_left")
        right = _int_array(children_right, "children_right")
        feat = _int_array(feature, "feature")
        thr = _float_array(threshold, "threshold")
        val = _float_array(value, "value")
        n = len(left)
        mgl = np.zeros(n, dtype=bool) if missing_go_to_left is None else np.asarray(missing_go_to_left)
        if mgl.ndim != 1 or mgl.dtype.kind not in "biu":
            raise ValueError("tree array 'missing_go_to_left' must be a 1-d bool array")
        if type(n_features) is not int or n_features < 1:
            raise ValueError(f"tree n_features must be a positive int, got {n_features!r}")
        if n < 1 or any(len(a) != n for a in (right, feat, thr, val, mgl)):
            raise ValueError("tree arrays must be non-empty and of one length")
        leaf = left == LEAF
        if not np.array_equal(leaf, right == LEAF):
            raise ValueError("a tree node has exactly one child")
        index = np.arange(n)
        inner = ~leaf
        if ((left[inner] <= index[inner]) | (left[inner] >= n) | (right[inner] <= index[inner])
                | (right[inner] >= n)).any():
            raise ValueError("a tree node's child is not numbered after it (or is out of range)")
        if ((feat[inner] < 0) | (feat[inner] >= n_features)).any():
            raise ValueError(f"a tree node splits on a feature outside 0..{n_features - 1}")
        self.children_left, self.children_right, self.feature = left, right, feat
        self.threshold, self.value, self.missing_go_to_left = thr, val, mgl.astype(bool)
        self.n_features = n_features

    @property
    def node_count(self) -> int:
        return len(self.children_left)

    @classmethod
    def from_sklearn(cls, estimator: Any) -> ArrayTree:
        """The arrays of a fitted scikit-learn regression tree (single output)."""
        tree = estimator.tree_
        if tree.n_outputs != 1 or tree.value.shape[1:] != (1, 1):
            raise ValueError("only single-output regression trees can be stored as arrays")
        mgl = getattr(tree, "missing_go_to_left", None)  # scikit-learn >= 1.3
        return cls(tree.children_left, tree.children_right, tree.feature, tree.threshold, tree.value[:, 0, 0],
                   int(tree.n_features), None if mgl is None else np.asarray(mgl, dtype=bool))

    def state(self) -> dict[str, np.ndarray]:
        index = np.int32 if self.node_count < 2**31 - 1 else np.int64
        return {"children_left": self.children_left.astype(index), "children_right": self.children_right.astype(index),
                "feature": self.feature.astype(index), "threshold": self.threshold.copy(),
                "value": self.value.copy(), "missing_go_to_left": self.missing_go_to_left.copy()}

    def apply(self, x: np.ndarray) -> np.ndarray:
        """The leaf each row of ``x`` reaches."""
        x = _check_x(x, self.n_features)
        return _descend(self.children_left, self.children_right, self.feature, self.threshold,
                        self.missing_go_to_left, np.zeros(1, dtype=np.intp), x).reshape(-1)

    def predict(self, x: np.ndarray, check_input: bool = True) -> np.ndarray:
        return self.value[self.apply(x)]


class ArrayForest:
    """The mean of regression trees, summed in tree order; ``estimators_`` lists the :class:`ArrayTree`\\ s."""

    def __init__(self, trees: list[ArrayTree], n_features: int):
        if not trees:
            raise ValueError("a forest needs at least one tree")
        if any(t.n_features != n_features for t in trees):
            raise ValueError("the forest's trees have different input widths")
        self.estimators_ = list(trees)
        self.n_features = n_features
        sizes = np.array([t.node_count for t in trees])
        self._roots = np.concatenate([[0], np.cumsum(sizes)[:-1]]).astype(np.intp)

        def flat_children(key: str) -> np.ndarray:
            parts = [np.where(getattr(t, key) == LEAF, LEAF, getattr(t, key) + root)
                     for t, root in zip(trees, self._roots, strict=True)]
            return np.concatenate(parts).astype(np.intp)

        self._left, self._right = flat_children("children_left"), flat_children("children_right")
        self._feature = np.concatenate([t.feature for t in trees])
        self._threshold = np.concatenate([t.threshold for t in trees])
        self._value = np.concatenate([t.value for t in trees])
        self._mgl = np.concatenate([t.missing_go_to_left for t in trees])

    @classmethod
    def from_sklearn(cls, forest: Any) -> ArrayForest:
        """A fitted ``ExtraTreesRegressor`` or ``RandomForestRegressor`` (TypeError for anything else)."""
        try:
            from sklearn.ensemble import ExtraTreesRegressor, RandomForestRegressor
        except ImportError:  # pragma: no cover - then it cannot be a scikit-learn forest either
            raise TypeError(f"{type(forest).__name__} is not a scikit-learn forest") from None
        if not isinstance(forest, (ExtraTreesRegressor, RandomForestRegressor)):
            raise TypeError(f"{type(forest).__name__} is not an ExtraTreesRegressor or RandomForestRegressor")
        if not hasattr(forest, "estimators_"):
            raise ValueError("the forest is not fitted")
        return cls([ArrayTree.from_sklearn(t) for t in forest.estimators_], int(forest.n_features_in_))

    def state(self) -> dict[str, Any]:
        return {"n_features": self.n_features, "trees": [t.state() for t in self.estimators_]}

    @classmethod
    def from_state(cls, state: dict[str, Any]) -> ArrayForest:
        n_features = state["n_features"]
        trees = state["trees"]
        if type(trees) is not list:
            raise ValueError("a forest's 'trees' must be a list")
        return cls([ArrayTree(t["children_left"], t["children_right"], t["feature"], t["threshold"], t["value"],
                              n_features, t.get("missing_go_to_left")) for t in trees], n_features)

    def tree_predictions(self, x: np.ndarray) -> np.ndarray:
        """(n_trees, n_rows): every tree's prediction, all trees descending together."""
        x = _check_x(x, self.n_features)
        n_trees, n = len(self.estimators_), len(x)
        out = np.empty((n_trees, n), dtype=np.float64)
        chunk = max(1, _MAX_ELEMENTS // n_trees)
        for start in range(0, n, chunk):
            rows = x[start: start + chunk]
            leaves = _descend(self._left, self._right, self._feature, self._threshold, self._mgl, self._roots, rows)
            out[:, start: start + len(rows)] = self._value[leaves]
        return out

    def predict(self, x: np.ndarray) -> np.ndarray:
        total = np.zeros(len(x), dtype=np.float64)
        for part in self.tree_predictions(x):
            total += part
        return total / len(self.estimators_)


def _descend(left, right, feature, threshold, mgl, roots: np.ndarray, x: np.ndarray) -> np.ndarray:
    """(len(roots), len(x)) leaf ids: every (tree, row) pair steps down one level per loop pass."""
    m, width = x.shape
    node = np.repeat(roots, m)
    row_offset = np.tile(np.arange(m, dtype=np.intp) * width, len(roots))
    flat_x = x.reshape(-1)
    active = np.flatnonzero(left[node] != LEAF)
    while active.size:
        at = node[active]
        v = flat_x[row_offset[active] + feature[at]]
        go_left = (v <= threshold[at]) | (np.isnan(v) & mgl[at])
        nxt = np.where(go_left, left[at], right[at])
        node[active] = nxt
        active = active[left[nxt] != LEAF]
    return node.reshape(len(roots), m)


def _check_x(x: np.ndarray, n_features: int) -> np.ndarray:
    x = np.ascontiguousarray(x, dtype=np.float32)
    if x.ndim != 2 or x.shape[1] != n_features:
        raise ValueError(f"expected inputs of shape (n, {n_features}), got {x.shape}")
    return x


def _int_array(a, name: str) -> np.ndarray:
    a = np.asarray(a)
    if a.ndim != 1 or a.dtype.kind not in "iu":
        raise ValueError(f"tree array {name!r} must be a 1-d integer array")
    return a.astype(np.intp)


def _float_array(a, name: str) -> np.ndarray:
    a = np.asarray(a)
    if a.ndim != 1 or a.dtype.kind != "f":
        raise ValueError(f"tree array {name!r} must be a 1-d float array")
    return a.astype(np.float64)
