"""The communication network: followers 1..N, the leader 0, and the matrices L, B, H = L + B.

Conventions (those of the thesis, §2.3.1):

* ``a[i, j] > 0`` when follower ``i`` receives follower ``j``'s position (an edge ``j -> i``);
  ``a[i, i] = 0``.  Followers are numbered 1..N in files and messages, 0..N-1 in arrays.
* ``b[i] > 0`` when follower ``i`` receives the leader's position (an edge ``0 -> i``).
* ``L = D - A`` with ``D = diag(sum_j a[i, j])`` is the Laplacian of the follower graph,
  ``B = diag(b)`` the pinning matrix and ``H = L + B`` (§2.3.1, used in (2.13)–(2.16)).

A graph file is JSON or YAML in one of two forms::

    {"name": "...", "followers": 10, "edges": [[2, 1], [2, 3]], "leader": [2, 5],
     "weights": [1, 1]}                       # optional, one per edge, default 1
    {"name": "...", "adjacency": [[0, 1], [0, 0]], "pinning": [0, 1]}

where ``[j, i]`` means follower ``i`` receives follower ``j``'s position.

Assumption 19 (a directed spanning tree rooted at the leader) is checked by a breadth-first
search from the leader; Lemma 18 (``H`` a nonsingular M-matrix) is checked independently through
the semipositivity characterisation of M-matrices: ``H`` is a Z-matrix, and it is a nonsingular
M-matrix if and only if some ``x > 0`` has ``H x > 0`` [BP94, Ch. 6, Thm 2.3 (I27)]; the
candidate ``x = H^{-1} 1`` is computed with a sparse LU factorisation and its residual checked.

References
----------
.. [BP94] A. Berman and R. J. Plemmons, *Nonnegative Matrices in the Mathematical Sciences*,
   SIAM, 1994.
"""

from __future__ import annotations

import json
import math
import numbers
from collections import deque
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import scipy.sparse as sps
import scipy.sparse.linalg as spla
from numpy.typing import ArrayLike, NDArray

from .exceptions import GraphError, InputError
from .validation import is_integer as _is_int

__all__ = ["Network", "load_graph_file", "parse_graph_dict", "random_network"]

_EDGE_FORM_KEYS = {"name", "followers", "edges", "leader", "weights"}
_MATRIX_FORM_KEYS = {"name", "adjacency", "pinning"}
#: Followers above which dense linear algebra is avoided (an N x N float64 array of this size
#: is 32 MB, and a dense eigendecomposition takes seconds).
DENSE_LIMIT = 2000


def _is_real(value):
    return isinstance(value, (numbers.Real, np.floating, np.integer)) and not isinstance(
        value, bool
    )


class Network:
    """A leader-follower communication network.

    Parameters
    ----------
    senders, receivers : array_like of int, shape (E,)
        Edge ``k`` is ``senders[k] -> receivers[k]``: follower ``receivers[k]`` receives follower
        ``senders[k]``'s position.  Followers are 0-based here.
    weights : array_like of float, shape (E,)
        Positive edge weights ``a[receiver, sender]``.
    pinning : array_like of float, shape (N,)
        ``b[i] >= 0``; ``b[i] > 0`` when follower ``i`` receives the leader's position.
    name : str, optional
        A label used in reports.

    Notes
    -----
    Use the constructors :meth:`from_edges`, :meth:`from_matrices`, :meth:`from_networkx` and
    :func:`load_graph_file`, which validate their input and name the offending item; the plain
    constructor assumes validated arrays.  The network is immutable.
    """

    def __init__(self, senders: ArrayLike, receivers: ArrayLike, weights: ArrayLike,
                 pinning: ArrayLike, name: str | None = None, source: str | None = None) -> None:
        self._senders = np.asarray(senders, dtype=np.int64)
        self._receivers = np.asarray(receivers, dtype=np.int64)
        self._weights = np.asarray(weights, dtype=float)
        self._pinning = np.asarray(pinning, dtype=float)
        self.name = name if name is not None else "graph"
        #: Where the network came from (a file path or "example NAME"), for messages.
        self.source = source
        N = self._pinning.size
        self._A = sps.csr_matrix(
            (self._weights, (self._receivers, self._senders)), shape=(N, N)
        )
        for arr in (self._senders, self._receivers, self._weights, self._pinning):
            arr.setflags(write=False)

    # ------------------------------------------------------------------ constructors
    @classmethod
    def from_edges(cls, followers: int, edges: Sequence[Sequence[int]], leader: Sequence[int],
                   weights: Sequence[float] | None = None, name: str | None = None, *,
                   source: str | None = None) -> Network:
        """Build a network from an edge list.

        Parameters
        ----------
        followers : int
            N >= 1.
        edges : sequence of [j, i]
            Follower ``i`` receives follower ``j``'s position (1-based).
        leader : sequence of int
            The followers (1-based) that receive the leader's position.
        weights : sequence of float, optional
            One positive finite weight per edge (default 1).
        name : str, optional
        source : str, optional
            Prefix for error messages (e.g. the file name).

        Raises
        ------
        GraphError
            Naming the offending edge, follower or weight.
        """
        where = f"{source}: " if source else ""
        if not _is_int(followers) or followers < 1:
            raise GraphError(f"{where}'followers' must be a positive integer, got {followers!r}")
        N = int(followers)
        senders, receivers = _edge_list(edges, N, where)
        w = _edge_weights(weights, senders, receivers, where)
        b = _pinning_of(leader, N, where)
        net = cls(senders, receivers, w, b, name=name, source=source)
        net._check_pinned(where)
        return net

    @classmethod
    def from_matrices(cls, adjacency: ArrayLike, pinning: ArrayLike, name: str | None = None, *,
                      source: str | None = None) -> Network:
        """Build a network from ``adjacency[i][j] = a_ij`` and the pinning vector ``b``.

        Raises
        ------
        GraphError
            For a non-square or non-numeric adjacency, a negative or non-finite entry, a
            non-zero diagonal entry (self-loop), or a pinning vector of the wrong length.
        """
        where = f"{source}: " if source else ""
        rows = _adjacency_rows(adjacency, where)
        senders, receivers, weights = _adjacency_edges(rows, where)
        b = _matrix_pinning(pinning, len(rows), where)
        net = cls(senders, receivers, weights, b, name=name, source=source)
        net._check_pinned(where)
        return net

    @classmethod
    def from_networkx(cls, G: Any, leader: Any = 0, weight: str | None = "weight",
                      name: str | None = None) -> Network:
        """Build a network from a :class:`networkx.DiGraph`.

        An edge ``u -> v`` means ``v`` receives ``u``'s position.  The node ``leader`` is the
        leader; every other node is a follower, numbered 1..N in sorted order of the labels
        (insertion order when the labels cannot be sorted).  An undirected graph is read as the
        directed graph with both orientations of every edge.  The edge attribute ``weight``
        (default 1) gives ``a_ij``.
        """
        import networkx as nx

        if not isinstance(G, nx.Graph):
            raise GraphError(f"expected a networkx graph, got {type(G).__name__}")
        if not G.is_directed():
            G = G.to_directed()
        if leader not in G:
            raise GraphError(f"the leader node {leader!r} is not in the graph")
        nodes = [n for n in G.nodes if n != leader]
        try:
            nodes = sorted(nodes)
        except TypeError:
            pass
        if not nodes:
            raise GraphError("the graph has no follower")
        senders, receivers, weights, b = _networkx_edges(G, leader, nodes, weight)
        net = cls(senders, receivers, weights, b, name=name or G.graph.get("name") or "graph")
        net._check_pinned("")
        return net

    def _check_pinned(self, where: str) -> None:
        if not np.any(self._pinning > 0):
            raise GraphError(f"{where}no follower is pinned to the leader ('leader' is empty)")

    # ------------------------------------------------------------------ basic data
    @property
    def N(self) -> int:
        """Number of followers."""
        return self._pinning.size

    @property
    def n_edges(self) -> int:
        """Number of follower-to-follower edges."""
        return self._senders.size

    @property
    def label(self) -> str | None:
        """The source (file or example) when known, else the name: used in messages."""
        return self.source or self.name

    @property
    def pinning(self) -> NDArray[np.float64]:
        """The pinning vector ``b`` (read-only array, shape (N,))."""
        return self._pinning

    @property
    def pinned(self) -> list[int]:
        """The followers (1-based) that receive the leader's position."""
        return [int(i) + 1 for i in np.flatnonzero(self._pinning > 0)]

    @property
    def edges(self) -> list[tuple[int, int, float]]:
        """The edges as 1-based ``(j, i, a_ij)`` triples, follower ``i`` receiving from ``j``."""
        return [
            (int(j) + 1, int(i) + 1, float(w))
            for j, i, w in zip(self._senders, self._receivers, self._weights)
        ]

    def in_neighbours(self, i: int) -> list[int]:
        """Followers (1-based) whose positions follower ``i`` (1-based) receives."""
        mask = self._receivers == i - 1
        return sorted(int(j) + 1 for j in self._senders[mask])

    @property
    def is_weighted(self) -> bool:
        """True when some weight or pinning gain differs from 1."""
        return bool(np.any(self._weights != 1.0) or np.any(self._pinning[self._pinning > 0] != 1))

    # ------------------------------------------------------------------ matrices
    @property
    def A_sparse(self) -> sps.csr_matrix:
        """Adjacency matrix ``A = [a_ij]`` (CSR)."""
        return self._A

    @property
    def H_sparse(self) -> sps.csr_matrix:
        """``H = L + B`` (CSR)."""
        degree = np.asarray(self._A.sum(axis=1)).ravel()
        return (sps.diags(degree + self._pinning) - self._A).tocsr()

    @property
    def A(self) -> NDArray[np.float64]:
        """Adjacency matrix ``A`` as a dense array, shape (N, N)."""
        return self._A.toarray()

    @property
    def L(self) -> NDArray[np.float64]:
        """Laplacian ``L = D - A`` of the follower graph (dense)."""
        degree = np.asarray(self._A.sum(axis=1)).ravel()
        return np.diag(degree) - self.A

    @property
    def B(self) -> NDArray[np.float64]:
        """Pinning matrix ``B = diag(b)`` (dense)."""
        return np.diag(self._pinning)

    @property
    def H(self) -> NDArray[np.float64]:
        """``H = L + B`` (dense), the matrix of Lemma 18 and (2.13)–(2.16)."""
        return self.L + self.B

    @property
    def h_max(self) -> float:
        """``h_max = max_ij |H_ij|`` of (2.16)."""
        H = self.H_sparse
        return float(abs(H).max())

    def H_norm(self) -> float:
        """Spectral norm ``||H||_2`` (used in k1 of (A.13)).

        Dense SVD up to :data:`DENSE_LIMIT` followers, a sparse Lanczos SVD beyond.
        """
        if self.N <= DENSE_LIMIT:
            return float(np.linalg.norm(self.H, 2))
        value = spla.svds(self.H_sparse.astype(float), k=1, return_singular_vectors=False,
                          tol=1e-12, random_state=0)
        return float(value[0])

    # ------------------------------------------------------------------ checks
    def unreachable_followers(self) -> list[int]:
        """Followers (1-based) that no directed path from the leader reaches."""
        out: list[list[int]] = [[] for _ in range(self.N)]
        for j, i in zip(self._senders, self._receivers):
            out[j].append(i)
        seen = np.zeros(self.N, dtype=bool)
        queue = deque(int(i) for i in np.flatnonzero(self._pinning > 0))
        seen[list(queue)] = True
        while queue:
            j = queue.popleft()
            for i in out[j]:
                if not seen[i]:
                    seen[i] = True
                    queue.append(i)
        return [int(i) + 1 for i in np.flatnonzero(~seen)]

    def has_spanning_tree(self) -> bool:
        """Assumption 19: the graph with the leader has a directed spanning tree rooted at 0."""
        return not self.unreachable_followers()

    def check_spanning_tree(self) -> None:
        """Raise :class:`GraphError` naming the followers the leader cannot reach."""
        missing = self.unreachable_followers()
        if missing:
            shown = ", ".join(str(i) for i in missing[:20])
            more = f" and {len(missing) - 20} more" if len(missing) > 20 else ""
            raise GraphError(
                f"{self.label}: no directed spanning tree rooted at the leader (Assumption 19): "
                f"the leader cannot reach follower{'s' if len(missing) > 1 else ''} {shown}{more}"
            )

    def semipositivity_vector(self) -> NDArray[np.float64] | None:
        """``x = H^{-1} 1``, the semipositivity witness of Lemma 18, or ``None`` if singular."""
        try:
            lu = spla.splu(self.H_sparse.tocsc())
        except RuntimeError:  # "Factor is exactly singular"
            return None
        x = lu.solve(np.ones(self.N))
        residual = np.abs(self.H_sparse @ x - 1.0).max()
        if not np.all(np.isfinite(x)) or residual > 1e-8 * max(1.0, np.abs(x).max()):
            return None
        return x

    def is_nonsingular_M_matrix(self) -> bool:
        """Lemma 18: whether ``H`` is a nonsingular M-matrix.

        ``H`` is a Z-matrix by construction; it is a nonsingular M-matrix iff ``x = H^{-1} 1``
        exists and is positive [BP94, Ch. 6, Thm 2.3 (I27)].  For small networks the
        eigenvalues are also checked (all with positive real part, Definition 13).
        """
        x = self.semipositivity_vector()
        if x is None or not np.all(x > 0):
            return False
        if self.N <= DENSE_LIMIT:
            eig = np.linalg.eigvals(self.H)
            if not np.all(eig.real > 0):
                return False
        return True

    # ------------------------------------------------------------------ conversions
    def to_dict(self) -> dict[str, Any]:
        """The graph-file form (edge list, with weights only when some differ from 1)."""
        if np.any((self._pinning != 0) & (self._pinning != 1)):
            return {"name": self.name, "adjacency": self.A.tolist(),
                    "pinning": self._pinning.tolist()}
        data = {
            "name": self.name,
            "followers": self.N,
            "edges": [[j, i] for j, i, _ in self.edges],
            "leader": self.pinned,
        }
        if np.any(self._weights != 1.0):
            data["weights"] = self._weights.tolist()
        return data

    def to_networkx(self) -> Any:
        """A :class:`networkx.DiGraph` with the leader as node 0 and followers 1..N."""
        import networkx as nx

        G = nx.DiGraph(name=self.name)
        G.add_nodes_from(range(self.N + 1))
        for j, i, w in self.edges:
            G.add_edge(j, i, weight=w)
        for k in np.flatnonzero(self._pinning > 0):
            G.add_edge(0, int(k) + 1, weight=float(self._pinning[k]))
        return G

    def summary(self) -> dict[str, Any]:
        """A dictionary describing the network (used by reports)."""
        return {
            "name": self.name,
            "followers": self.N,
            "edges": self.n_edges,
            "pinned": self.pinned,
            "spanning_tree": self.has_spanning_tree(),
            "weighted": self.is_weighted,
        }

    def __repr__(self):
        return (f"Network(name={self.name!r}, followers={self.N}, edges={self.n_edges}, "
                f"pinned={self.pinned})")


def random_network(N: int, edges_per_follower: float = 3, seed: int = 0,
                   name: str | None = None) -> Network:
    """A random digraph of ``N`` followers: a spanning tree rooted at the leader, about
    ``edges_per_follower · N`` edges, unit weights, and about ``N/50`` pinned followers (at
    least the tree's root).

    The family of the scaling benchmarks (``benchmarks/``) and of the tests: the tree (each
    follower in a random order receives from one earlier follower) guarantees Assumption 19;
    the other edges are drawn uniformly, so with two or more per follower most followers sit
    in one strongly connected block with cycles.  The same ``seed`` gives the same graph.
    """
    if N < 1:
        raise InputError(f"a random network needs at least one follower, got {N!r}")
    rng = np.random.default_rng(seed)
    order = rng.permutation(N)
    pairs = set()
    for k in range(1, N):
        pairs.add((int(order[rng.integers(0, k)]), int(order[k])))
    possible = N * (N - 1)
    while len(pairs) < min(edges_per_follower * N, possible):
        j, i = (int(v) for v in rng.integers(0, N, size=2))
        if i != j:
            pairs.add((j, i))
    pins = {int(order[0])} | {int(v) for v in rng.choice(N, max(1, N // 50), replace=False)}
    pinning = np.zeros(N)
    pinning[list(pins)] = 1.0
    if not pairs:  # one follower: pinned, no edge
        return Network([], [], [], pinning, name=name or f"random-{N}")
    senders, receivers = zip(*sorted(pairs))
    return Network(senders, receivers, np.ones(len(senders)), pinning,
                   name=name or f"random-{N}")


def parse_graph_dict(data: dict[str, Any], source: str = "graph",
                     name: str | None = None) -> Network:
    """Build a :class:`Network` from the dictionary form of a graph file.

    Parameters
    ----------
    data : dict
        Either the edge form (``followers``, ``edges``, ``leader``, optional ``weights``) or
        the matrix form (``adjacency``, ``pinning``); ``name`` is optional in both.
    source : str
        Used to prefix error messages (normally the file name).
    name : str, optional
        Name to use when ``data`` has none.
    """
    form = _graph_form(data, source)
    label = data.get("name", name)
    if label is not None and not isinstance(label, str):
        raise GraphError(f"{source}: 'name' must be a string, got {label!r}")
    if form == "matrix":
        for key in ("adjacency", "pinning"):
            if key not in data:
                raise GraphError(f"{source}: missing key '{key}' of the matrix form")
        return Network.from_matrices(data["adjacency"], data["pinning"], name=label, source=source)
    for key in ("followers", "edges", "leader"):
        if key not in data:
            raise GraphError(f"{source}: missing key '{key}' of the edge-list form")
    return Network.from_edges(data["followers"], data["edges"], data["leader"],
                              data.get("weights"), name=label, source=source)


def _graph_form(data: Any, source: str) -> str:
    """``"matrix"`` or ``"edge-list"``: the form of a graph's mapping, whose keys must be
    strings of that form."""
    if not isinstance(data, dict):
        raise GraphError(f"{source}: a graph must be a mapping (object), got {type(data).__name__}")
    keys = set(data)
    for key in data:  # file order, not set order: the first bad key is named
        if not isinstance(key, str):
            raise GraphError(f"{source}: key {key!r} is not a string")
    if "adjacency" in keys or "pinning" in keys:
        allowed, form = _MATRIX_FORM_KEYS, "matrix"
    else:
        allowed, form = _EDGE_FORM_KEYS, "edge-list"
    unknown = sorted(keys - allowed)
    if unknown:
        raise GraphError(
            f"{source}: unknown key{'s' if len(unknown) > 1 else ''} "
            f"{', '.join(repr(k) for k in unknown)} for the {form} form "
            f"(allowed: {', '.join(sorted(allowed))})"
        )
    return form


def load_graph_file(path: str | Path) -> Network:
    """Read a graph file (``.json``, ``.yaml`` or ``.yml``) and return a :class:`Network`.

    Raises
    ------
    InputError
        If the file is missing or unreadable, or is not valid JSON/YAML (with line and column).
    GraphError
        If its content is not a valid graph.
    """
    path = Path(path)
    data = read_data_file(path, what="graph file")
    return parse_graph_dict(data, source=str(path), name=path.stem)


def read_data_file(path, what="file", error=InputError):
    """The parsed content (JSON or YAML, :func:`parse_text`) of the file ``path``.

    Raises ``error`` (an :class:`InputError` subclass) with one line naming the file when it is
    missing, a directory, unreadable or not UTF-8; parse errors are :class:`InputError` with
    the line and column.
    """
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise error(f"{path}: no such file") from None
    except IsADirectoryError:
        raise error(f"{path}: is a directory, not a {what}") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise error(f"{path}: cannot read: {exc}") from None
    return parse_text(text, path)


def parse_text(text, path):
    """Parse JSON or YAML text from ``path`` (chosen by extension; JSON first otherwise)."""
    suffix = Path(path).suffix.lower()
    if suffix in (".yaml", ".yml"):
        return _parse_yaml(text, path)
    if suffix == ".json":
        return _parse_json(text, path)
    try:
        return json.loads(text)
    except json.JSONDecodeError:
        return _parse_yaml(text, path)


def _parse_json(text, path):
    try:
        return json.loads(text)
    except json.JSONDecodeError as exc:
        raise InputError(
            f"{path}: invalid JSON at line {exc.lineno}, column {exc.colno}: {exc.msg}"
        ) from None


def _parse_yaml(text, path):
    import yaml

    try:
        return yaml.safe_load(text)
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        problem = getattr(exc, "problem", None) or str(exc).splitlines()[0]
        if mark is not None:
            raise InputError(
                f"{path}: invalid YAML at line {mark.line + 1}, column {mark.column + 1}: "
                f"{problem}"
            ) from None
        raise InputError(f"{path}: invalid YAML: {problem}") from None


def _edge_list(edges, N, where):
    """0-based ``(senders, receivers)`` of ``[j, i]`` pairs (1-based followers), refusing a
    malformed pair, a follower outside 1..N, a self-loop or a repeated edge."""
    if not isinstance(edges, (list, tuple)):
        raise GraphError(f"{where}'edges' must be a list of [j, i] pairs, got {edges!r}")
    senders, receivers, seen = [], [], {}
    for k, edge in enumerate(edges):
        if (
            not isinstance(edge, (list, tuple))
            or len(edge) != 2
            or not all(_is_int(x) for x in edge)
        ):
            raise GraphError(
                f"{where}edge #{k + 1} must be a pair of follower numbers [j, i], "
                f"got {edge!r}"
            )
        j, i = int(edge[0]), int(edge[1])
        for agent in (j, i):
            if not 1 <= agent <= N:
                extra = " (the leader 0 is listed under 'leader')" if agent == 0 else ""
                raise GraphError(
                    f"{where}edge #{k + 1} [{j}, {i}] names follower {agent} outside "
                    f"1..{N}{extra}"
                )
        if i == j:
            raise GraphError(f"{where}edge #{k + 1} [{j}, {i}] is a self-loop")
        if (j, i) in seen:
            raise GraphError(
                f"{where}edge #{k + 1} [{j}, {i}] duplicates edge #{seen[(j, i)] + 1}"
            )
        seen[(j, i)] = k
        senders.append(j - 1)
        receivers.append(i - 1)
    return senders, receivers


def _edge_weights(weights, senders, receivers, where):
    """One positive finite weight per edge (all 1 when ``weights`` is None)."""
    if weights is None:
        return [1.0] * len(senders)
    if not isinstance(weights, (list, tuple)):
        raise GraphError(f"{where}'weights' must be a list, got {weights!r}")
    if len(weights) != len(senders):
        raise GraphError(
            f"{where}'weights' has {len(weights)} entries but there are "
            f"{len(senders)} edges"
        )
    w = []
    for k, value in enumerate(weights):
        edge = f"[{senders[k] + 1}, {receivers[k] + 1}]"
        if not _is_real(value):
            raise GraphError(f"{where}weight of edge {edge} is not a number: {value!r}")
        value = float(value)
        if not math.isfinite(value):
            raise GraphError(f"{where}weight of edge {edge} is not finite: {value!r}")
        if value <= 0:
            raise GraphError(f"{where}weight of edge {edge} must be > 0, got {value!r}")
        w.append(value)
    return w


def _pinning_of(leader, N, where):
    """The pinning vector b of the followers (1-based) listed as receiving the leader."""
    if not isinstance(leader, (list, tuple)):
        raise GraphError(f"{where}'leader' must be a list of follower numbers, got {leader!r}")
    b = np.zeros(N)
    for k, agent in enumerate(leader):
        if not _is_int(agent):
            raise GraphError(
                f"{where}leader entry #{k + 1} is not a follower number: {agent!r}"
            )
        if not 1 <= agent <= N:
            raise GraphError(
                f"{where}leader entry #{k + 1} names follower {agent} outside 1..{N}"
            )
        if b[agent - 1]:
            raise GraphError(f"{where}leader entry #{k + 1} repeats follower {agent}")
        b[agent - 1] = 1.0
    return b


def _networkx_edges(G: Any, leader: Any, nodes: Sequence[Any], weight: str | None
                    ) -> tuple[list[int], list[int], list[float], NDArray[np.float64]]:
    """``(senders, receivers, weights, b)`` of a directed networkx graph: the follower edges
    (0-based, ``nodes`` in order) and the pinning vector, refusing an invalid weight, a
    self-loop or an edge into the leader."""
    index = {n: k for k, n in enumerate(nodes)}
    senders: list[int] = []
    receivers: list[int] = []
    weights: list[float] = []
    b = np.zeros(len(nodes))
    for u, v, data in G.edges(data=True):
        w = data.get(weight, 1.0)
        if not _is_real(w) or not math.isfinite(float(w)) or float(w) <= 0:
            raise GraphError(f"edge {u!r} -> {v!r} has an invalid weight {w!r} (need > 0)")
        if u == v:
            raise GraphError(f"edge {u!r} -> {v!r} is a self-loop")
        if v == leader:
            raise GraphError(
                f"edge {u!r} -> {v!r} points into the leader, which receives nothing"
            )
        if u == leader:
            b[index[v]] = float(w)
        else:
            senders.append(index[u])
            receivers.append(index[v])
            weights.append(float(w))
    return senders, receivers, weights, b


def _adjacency_rows(adjacency: ArrayLike, where: str) -> list[Any]:
    """The rows of a square adjacency (a non-empty list of lists)."""
    rows = adjacency.tolist() if isinstance(adjacency, np.ndarray) else adjacency
    if not isinstance(rows, (list, tuple)) or len(rows) == 0:
        raise GraphError(f"{where}'adjacency' must be a non-empty list of rows")
    N = len(rows)
    for r, row in enumerate(rows):
        if not isinstance(row, (list, tuple)):
            raise GraphError(f"{where}adjacency row {r + 1} is not a list: {row!r}")
        if len(row) != N:
            raise GraphError(
                f"{where}adjacency is not square: row {r + 1} has {len(row)} entries, "
                f"expected {N}"
            )
    return list(rows)


def _nonnegative_entry(value: Any, label: str, where: str) -> float:
    """A finite number >= 0 (an adjacency or pinning entry, named ``label`` in errors)."""
    if not _is_real(value):
        raise GraphError(f"{where}{label} is not a number: {value!r}")
    value = float(value)
    if not math.isfinite(value):
        raise GraphError(f"{where}{label} is not finite: {value!r}")
    if value < 0:
        raise GraphError(f"{where}{label} = {value!r} is negative")
    return value


def _adjacency_edges(rows: Sequence[Sequence[Any]], where: str
                     ) -> tuple[list[int], list[int], list[float]]:
    """0-based ``(senders, receivers, weights)`` of the non-zero entries ``a_ij`` (refusing a
    diagonal entry: a self-loop)."""
    senders: list[int] = []
    receivers: list[int] = []
    weights: list[float] = []
    for i, row in enumerate(rows):
        for j, entry in enumerate(row):
            cell = f"adjacency[{i + 1}][{j + 1}]"
            value = _nonnegative_entry(entry, cell, where)
            if value == 0:
                continue
            if i == j:
                raise GraphError(f"{where}{cell} = {value!r} is a self-loop")
            senders.append(j)
            receivers.append(i)
            weights.append(value)
    return senders, receivers, weights


def _matrix_pinning(pinning: ArrayLike, N: int, where: str) -> NDArray[np.float64]:
    """The pinning vector ``b`` of the matrix form: ``N`` finite numbers >= 0."""
    pins = pinning.tolist() if isinstance(pinning, np.ndarray) else pinning
    if not isinstance(pins, (list, tuple)):
        raise GraphError(f"{where}'pinning' must be a list of {N} numbers, got {pinning!r}")
    if len(pins) != N:
        raise GraphError(
            f"{where}'pinning' has {len(pins)} entries but the adjacency has {N} followers"
        )
    b = np.zeros(N)
    for i, value in enumerate(pins):
        b[i] = _nonnegative_entry(value, f"pinning[{i + 1}]", where)
    return b
