"""The plain-torch TransformerConv against PyG's, weight for weight."""

import pytest
import torch

from gotpr.model.attention import TransformerConv

pyg = pytest.importorskip("torch_geometric.nn")


def _random_graph(n: int, m: int, gen: torch.Generator) -> torch.Tensor:
    edges = torch.randint(0, n, (2, m), generator=gen)
    return edges[:, edges[0] != edges[1]]


@pytest.mark.parametrize("edge_dim", [None, 16])
def test_same_function_as_pyg_on_a_graph(edge_dim):
    gen = torch.Generator().manual_seed(0)
    theirs = pyg.TransformerConv(32, 8, heads=4, edge_dim=edge_dim).eval()
    ours = TransformerConv(32, 8, heads=4, edge_dim=edge_dim).eval()
    ours.load_state_dict(theirs.state_dict())  # same names and shapes, strict
    x = torch.randn(40, 32, generator=gen)
    edges = _random_graph(40, 120, gen)  # some nodes receive nothing: root term only
    attr = torch.randn(edges.shape[1], edge_dim, generator=gen) if edge_dim else None
    expected = theirs(x, edges, attr)
    assert torch.allclose(ours(x, edges, attr), expected, atol=1e-5)


def test_same_function_as_pyg_bipartite():
    gen = torch.Generator().manual_seed(1)
    theirs = pyg.TransformerConv((24, 24), 6, heads=4).eval()
    ours = TransformerConv((24, 24), 6, heads=4).eval()
    ours.load_state_dict(theirs.state_dict())
    xs, xd = torch.randn(7, 24, generator=gen), torch.randn(5, 24, generator=gen)
    pairs = torch.cartesian_prod(torch.arange(7), torch.arange(5)).T
    assert torch.allclose(ours((xs, xd), pairs), theirs((xs, xd), pairs), atol=1e-5)


def test_gradients_match_pyg():
    gen = torch.Generator().manual_seed(2)
    theirs = pyg.TransformerConv(16, 4, heads=2, edge_dim=8)
    ours = TransformerConv(16, 4, heads=2, edge_dim=8)
    ours.load_state_dict(theirs.state_dict())
    x = torch.randn(12, 16, generator=gen)
    edges = _random_graph(12, 30, gen)
    attr = torch.randn(edges.shape[1], 8, generator=gen)
    theirs.eval(), ours.eval()
    theirs(x, edges, attr).square().sum().backward()
    ours(x, edges, attr).square().sum().backward()
    for (name, a), b in zip(theirs.named_parameters(), ours.parameters(), strict=True):
        assert torch.allclose(a.grad, b.grad, atol=1e-4), name
