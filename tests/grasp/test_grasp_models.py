"""Networks: shapes, the per-point first layer, cached sampling plans, the popular baseline."""

import torch

from gripsense.grasp.models import ModelConfig, PointNet2, build_model
from gripsense.grasp.reference import ReferencePointNet2
from gripsense.grasp.sampling import gather_points


def cloud(batch, n, seed=0):
    g = torch.Generator().manual_seed(seed)
    x = torch.randn(batch, n, 3, generator=g)
    return x / x.norm(dim=-1, keepdim=True).amax(1, keepdim=True)


def test_every_architecture_and_head_gives_its_outputs():
    for arch in ("pointnet", "pointnet2", "pointnet2-msg"):
        for head, size in (("quat", 4), ("6d", 6)):
            net = build_model(ModelConfig(arch, head, num_points=64, width=0.125)).eval()
            out = net(cloud(3, 64))
            assert out.shape == (3, size) and torch.isfinite(out).all()


def test_cached_plan_gives_the_same_output_even_after_a_rotation_about_z():
    torch.manual_seed(0)
    net = build_model(ModelConfig("pointnet2", num_points=128, width=0.125)).eval()
    x = cloud(2, 128, 1)
    plan = net.sampling_plan(x)
    assert torch.allclose(net(x), net(x, plan))
    c, s = 0.6, 0.8
    rz = torch.tensor([[c, -s, 0], [s, c, 0], [0, 0, 1.0]])
    turned = x @ rz.T
    assert torch.allclose(net(turned), net(turned, plan), atol=1e-5)


def test_first_layer_before_grouping_equals_grouping_first():
    torch.manual_seed(0)
    net = PointNet2(ModelConfig("pointnet2", num_points=128, width=0.25)).eval()
    x = cloud(2, 128, 2)
    plan = net.sampling_plan(x)
    centres, features = net.levels[0](x, None, plan[0])
    level = net.levels[1]
    got_xyz, got = level(centres, features, plan[1])
    idx_c, (groups,) = plan[1]
    new_xyz = gather_points(centres, idx_c)
    grouped = torch.cat([gather_points(centres, groups) - new_xyz.unsqueeze(2), gather_points(features, groups)], -1)
    h = level.first[0](grouped)
    h = torch.relu(level.first_norm[0](h.reshape(-1, h.shape[-1]))).view(h.shape)
    expected = level.rest[0](h).amax(2)
    assert torch.allclose(got, expected, atol=1e-5)


def test_width_one_matches_the_paper_network_size():
    ours = sum(p.numel() for p in build_model(ModelConfig()).parameters())
    popular = sum(p.numel() for p in ReferencePointNet2().parameters())
    # Same layers; ours drops the biases that batch norm cancels.
    assert 0.99 * popular < ours <= popular


def test_training_step_changes_weights_and_bad_config_is_refused():
    net = build_model(ModelConfig("pointnet2", num_points=64, width=0.125))
    before = [p.clone() for p in net.parameters()]
    out = net(cloud(4, 64))
    out.square().mean().backward()
    torch.optim.SGD(net.parameters(), lr=0.1).step()
    assert any(not torch.equal(a, b) for a, b in zip(before, net.parameters()))
    try:
        build_model(ModelConfig("dgcnn"))
    except ValueError as exc:
        assert "dgcnn" in str(exc)
    else:
        raise AssertionError("accepted an unknown architecture")


def test_folding_batch_norm_keeps_eval_outputs():
    from gripsense.grasp.models import fold_batch_norm

    for arch in ("pointnet", "pointnet2", "pointnet2-msg"):
        torch.manual_seed(1)
        net = build_model(ModelConfig(arch, num_points=64, width=0.125))
        net.train()
        for _ in range(3):   # give the running statistics something other than 0 and 1
            net(cloud(8, 64, 5) * 0.7 + 0.1)
        net.eval()
        folded = fold_batch_norm(net)
        assert not any(isinstance(m, torch.nn.BatchNorm1d) for m in folded.modules())
        x = cloud(3, 64, 6)
        assert torch.allclose(net(x), folded(x), atol=1e-4)
