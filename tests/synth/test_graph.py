"""The network model: loading, L, B, H, Assumption 19 and Lemma 18, and every bad input."""

import json

import networkx as nx
import numpy as np
import pytest

from synth.examples import EXAMPLE_SETS, EXAMPLES, load_example, resolve_graphs
from synth.exceptions import GraphError, InputError
from synth.graph import Network, load_graph_file, parse_graph_dict

FIG23_EDGES = [(2, 1), (2, 3), (3, 4), (4, 5), (4, 6), (5, 6), (6, 7), (7, 8), (9, 8), (3, 9),
               (10, 9), (1, 10)]


def test_fig23_matrices(fig23):
    # built by hand from the edge list of thesis-examples.md
    A = np.zeros((10, 10))
    for j, i in FIG23_EDGES:
        A[i - 1, j - 1] = 1
    b = np.zeros(10)
    b[[1, 4]] = 1
    assert np.array_equal(fig23.A, A)
    assert np.array_equal(fig23.L, np.diag(A.sum(1)) - A)
    assert np.array_equal(fig23.B, np.diag(b))
    assert np.array_equal(fig23.H, np.diag(A.sum(1)) - A + np.diag(b))
    assert np.array_equal(fig23.H_sparse.toarray(), fig23.H)
    # thesis-examples.md: H has eigenvalues 1 (x6) and 2 (x4)
    eig = np.sort(np.linalg.eigvals(fig23.H).real)
    assert np.allclose(eig, [1] * 6 + [2] * 4, atol=1e-9)
    assert fig23.h_max == 2.0
    assert fig23.pinned == [2, 5]
    assert fig23.in_neighbours(8) == [7, 9]
    assert fig23.has_spanning_tree() and fig23.is_nonsingular_M_matrix()


def test_H_norm_matches_svd(fig23):
    assert fig23.H_norm() == pytest.approx(np.linalg.svd(fig23.H, compute_uv=False)[0], rel=1e-12)


@pytest.mark.parametrize("name", sorted(EXAMPLES))
def test_examples_have_spanning_trees(name):
    net = load_example(name)
    assert net.has_spanning_tree()
    assert net.is_nonsingular_M_matrix()
    assert net.source == f"example {name}"


def test_example_set_resolves_to_three_graphs():
    graphs = resolve_graphs("thesis-fig-2.16")
    assert [n.name for n, _ in graphs] == list(EXAMPLE_SETS["thesis-fig-2.16"])
    assert all(n.N == 4 for n, _ in graphs)


def test_matrix_form_and_edge_form_agree(fig23):
    other = Network.from_matrices(fig23.A.tolist(), fig23.pinning.tolist(), name="m")
    assert np.array_equal(other.H, fig23.H)
    again = parse_graph_dict(fig23.to_dict(), source="roundtrip")
    assert np.array_equal(again.H, fig23.H)


def test_weights(tmp_path):
    path = tmp_path / "w.yaml"
    path.write_text("followers: 3\nedges: [[1, 2], [2, 3]]\nleader: [1]\nweights: [0.5, 2]\n")
    net = load_graph_file(path)
    assert net.A[1, 0] == 0.5 and net.A[2, 1] == 2.0
    assert net.H[2, 2] == 2.0 and net.is_weighted
    assert net.name == "w" and net.source == str(path)


def test_networkx_roundtrip(fig23):
    G = fig23.to_networkx()
    assert isinstance(G, nx.DiGraph) and G.has_edge(0, 2) and G.has_edge(2, 1)
    back = Network.from_networkx(G)
    assert np.array_equal(back.H, fig23.H)
    # arbitrary labels: sorted, leader given by name
    H = nx.DiGraph()
    H.add_edges_from([("L", "b"), ("b", "a")])
    net = Network.from_networkx(H, leader="L")
    assert net.N == 2 and net.pinned == [2] and net.A[0, 1] == 1


def test_networkx_errors():
    G = nx.DiGraph([(0, 1), (1, 0)])
    with pytest.raises(GraphError, match="points into the leader"):
        Network.from_networkx(G)
    with pytest.raises(GraphError, match="leader node 9"):
        Network.from_networkx(nx.DiGraph([(0, 1)]), leader=9)
    G = nx.DiGraph([(0, 1), (1, 2)])
    G.add_edge(1, 1)
    with pytest.raises(GraphError, match="self-loop"):
        Network.from_networkx(G)
    G = nx.DiGraph([(1, 2)])
    G.add_node(0)
    with pytest.raises(GraphError, match="no follower is pinned"):
        Network.from_networkx(G)


def test_spanning_tree_names_unreachable():
    net = Network.from_edges(5, [[1, 2], [3, 4], [4, 5]], [1], source="g.json")
    assert net.unreachable_followers() == [3, 4, 5]
    with pytest.raises(GraphError, match=r"g.json: .*cannot reach followers 3, 4, 5"):
        net.check_spanning_tree()
    assert not net.is_nonsingular_M_matrix()  # Lemma 18: equivalent to the spanning tree


EDGE_ERRORS = [
    ({"followers": 3, "edges": [[1, 2], [2, 4]], "leader": [1]},
     r"edge #2 \[2, 4\] names follower 4 outside 1..3"),
    ({"followers": 3, "edges": [[0, 2]], "leader": [1]},
     r"names follower 0 outside 1..3 \(the leader 0"),
    ({"followers": 3, "edges": [[2, 2]], "leader": [1]}, r"edge #1 \[2, 2\] is a self-loop"),
    ({"followers": 3, "edges": [[1, 2], [1, 2]], "leader": [1]},
     r"edge #2 \[1, 2\] duplicates edge #1"),
    ({"followers": 3, "edges": [[1, 2]], "leader": [4]},
     r"leader entry #1 names follower 4 outside 1..3"),
    ({"followers": 3, "edges": [[1, 2]], "leader": [1, 1]}, r"leader entry #2 repeats follower 1"),
    ({"followers": 3, "edges": [[1, 2]], "leader": []}, r"no follower is pinned to the leader"),
    ({"followers": 3, "edges": [[1, 2]], "leader": [1], "weights": [-1]},
     r"weight of edge \[1, 2\] must be > 0, got -1"),
    ({"followers": 3, "edges": [[1, 2]], "leader": [1], "weights": [0]},
     r"weight of edge \[1, 2\] must be > 0, got 0"),
    ({"followers": 3, "edges": [[1, 2]], "leader": [1], "weights": [float("inf")]},
     r"weight of edge \[1, 2\] is not finite"),
    ({"followers": 3, "edges": [[1, 2]], "leader": [1], "weights": [float("nan")]},
     r"weight of edge \[1, 2\] is not finite"),
    ({"followers": 3, "edges": [[1, 2]], "leader": [1], "weights": ["x"]},
     r"weight of edge \[1, 2\] is not a number"),
    ({"followers": 3, "edges": [[1, 2]], "leader": [1], "weights": [1, 1]},
     r"'weights' has 2 entries but there are 1 edges"),
    ({"followers": 0, "edges": [], "leader": []}, r"'followers' must be a positive integer, got 0"),
    ({"followers": 2.5, "edges": [], "leader": [1]}, r"'followers' must be a positive integer"),
    ({"followers": 3, "edges": [[1, "a"]], "leader": [1]},
     r"edge #1 must be a pair of follower numbers"),
    ({"followers": 3, "edges": [[1, 2, 3]], "leader": [1]}, r"edge #1 must be a pair"),
    ({"followers": 3, "edges": [[1, 2]], "leader": [1], "colour": "red"},
     r"unknown key 'colour' for the edge-list form"),
    ({"followers": 3, "edges": [[1, 2]]}, r"missing key 'leader'"),
    ({"adjacency": [[0, 1], [0]], "pinning": [1, 0]},
     r"adjacency is not square: row 2 has 1 entries, expected 2"),
    ({"adjacency": [[0, "x"], [0, 0]], "pinning": [1, 0]}, r"adjacency\[1\]\[2\] is not a number"),
    ({"adjacency": [[0, -1], [0, 0]], "pinning": [1, 0]},
     r"adjacency\[1\]\[2\] = -1.0 is negative"),
    ({"adjacency": [[1, 0], [1, 0]], "pinning": [1, 0]},
     r"adjacency\[1\]\[1\] = 1.0 is a self-loop"),
    ({"adjacency": [[0, float("nan")], [0, 0]], "pinning": [1, 0]},
     r"adjacency\[1\]\[2\] is not finite"),
    ({"adjacency": [[0, 0], [1, 0]], "pinning": [1, 0, 0]},
     r"'pinning' has 3 entries but the adjacency has 2"),
    ({"adjacency": [[0, 0], [1, 0]], "pinning": [0, 0]}, r"no follower is pinned"),
    ({"adjacency": [[0, 0], [1, 0]], "pinning": [1, -1]}, r"pinning\[2\] = -1.0 is negative"),
    ({"adjacency": [[0, 0], [1, 0]], "pinning": [1, 0], "edges": []},
     r"unknown key 'edges' for the matrix form"),
    ([1, 2], r"a graph must be a mapping"),
]


@pytest.mark.parametrize("data, message", EDGE_ERRORS)
def test_bad_graphs_name_the_culprit(data, message):
    with pytest.raises(GraphError, match=message) as info:
        parse_graph_dict(data, source="bad.json")
    assert str(info.value).startswith("bad.json: ")
    assert "\n" not in str(info.value)


def test_file_errors(tmp_path):
    with pytest.raises(InputError, match=r"missing.json: no such file"):
        load_graph_file(tmp_path / "missing.json")
    with pytest.raises(InputError, match="is a directory"):
        load_graph_file(tmp_path)
    bad = tmp_path / "bad.json"
    bad.write_text('{\n  "followers": 3,\n  "edges": [[1, 2]],\n}\n')
    with pytest.raises(InputError, match=r"bad.json: invalid JSON at line 4, column 1"):
        load_graph_file(bad)
    bad = tmp_path / "bad.yaml"
    bad.write_text("followers: 3\nedges: [[1, 2], [2, 3]\nleader: [1]\n")
    with pytest.raises(InputError, match=r"bad.yaml: invalid YAML at line 3, column 1"):
        load_graph_file(bad)
    binary = tmp_path / "bin.json"
    binary.write_bytes(b"\xff\xfe\x00")
    with pytest.raises(InputError, match="cannot read"):
        load_graph_file(binary)


def test_yaml_and_json_same_keys(tmp_path, fig23):
    data = fig23.to_dict()
    (tmp_path / "g.json").write_text(json.dumps(data))
    import yaml

    (tmp_path / "g.yml").write_text(yaml.safe_dump(data))
    a = load_graph_file(tmp_path / "g.json")
    b = load_graph_file(tmp_path / "g.yml")
    assert np.array_equal(a.H, b.H) and a.name == b.name == "thesis-fig-2.3"
