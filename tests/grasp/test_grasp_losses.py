"""Losses: eq. 1 and eq. 2 values, safe gradients at convergence, symmetric option, 6-D head."""

import numpy as np
import torch
from scipy.spatial.transform import Rotation

from gripsense.grasp.losses import geodesic_angle, grasp_loss, matrix_to_quaternion, sixd_to_matrix
from gripsense.grasp.rotations import canonical_real_part, equivalent_grasps, geodesic_deg, quat_multiply


def quats(n, seed):
    return torch.from_numpy(Rotation.random(n, random_state=seed).as_quat(scalar_first=True))


def test_geodesic_angle_is_eq2():
    p, t = quats(50, 1), quats(50, 2)
    assert np.allclose(np.degrees(geodesic_angle(p, t).numpy()), geodesic_deg(p.numpy(), t.numpy()), atol=1e-5)
    assert torch.allclose(geodesic_angle(-p, t), geodesic_angle(p, t))


def test_geodesic_gradient_is_finite_at_zero_error_and_at_the_sign_flip():
    t = quats(4, 3).float()
    for pred in (t.clone(), -t.clone(), 2.0 * t.clone()):
        pred.requires_grad_(True)
        loss = grasp_loss(pred, t, "geodesic")
        loss.backward()
        assert loss.item() < 1e-3
        assert torch.isfinite(pred.grad).all() and pred.grad.abs().max() < 10


def test_euclidean_is_eq1_and_sign_sensitive():
    t = quats(8, 4).float()
    assert grasp_loss(t, t, "euclidean").item() < 1e-5
    assert np.isclose(grasp_loss(-t, t, "euclidean").item(), 2.0, atol=1e-5)
    assert grasp_loss(torch.zeros_like(t), t, "euclidean").item() > 0.99


def test_symmetric_loss_accepts_the_jaw_flip():
    t = canonical_real_part(Rotation.random(6, random_state=5).as_quat(scalar_first=True))
    flipped = torch.from_numpy(quat_multiply(t, [0, 0, 0, 1])).float()
    eq = torch.from_numpy(np.stack([equivalent_grasps(q, 2) for q in t])).float()
    target = torch.from_numpy(t).float()
    assert grasp_loss(flipped, target, "geodesic").item() > 1.0
    for loss in ("geodesic", "euclidean"):
        assert grasp_loss(flipped, target, loss, equivalents=eq).item() < 1e-3
        assert grasp_loss(-flipped, target, loss, equivalents=eq).item() < 1e-3


def test_round_objects_are_compared_by_approach_axis_only():
    from gripsense.grasp.annotate import top_down_quaternion

    # The labels of round objects: top-down, where a turn about base z is one about the TCP z.
    t = top_down_quaternion(np.random.default_rng(7).uniform(-np.pi, np.pi, 6))
    about_z = Rotation.from_euler("z", 40, degrees=True).as_quat(scalar_first=True)
    turned = torch.from_numpy(quat_multiply(about_z, t)).float()
    tilted = torch.from_numpy(quat_multiply(t, Rotation.from_euler("x", 30, degrees=True)
                                            .as_quat(scalar_first=True))).float()
    eq = torch.from_numpy(np.stack([equivalent_grasps(q, 0) for q in t])).float()
    target = torch.from_numpy(t).float()
    everything, nothing = torch.ones(6, dtype=torch.bool), torch.zeros(6, dtype=torch.bool)
    turned.requires_grad_(True)
    loss = grasp_loss(turned, target, "geodesic", equivalents=eq, yaw_free=everything)
    loss.backward()
    assert loss.item() < 1e-3 and torch.isfinite(turned.grad).all()
    assert np.isclose(grasp_loss(turned, target, "geodesic", equivalents=eq, yaw_free=nothing).item(),
                      np.radians(40), atol=1e-3)
    # A tilted approach still costs its angle: 30° about the TCP's own x tilts its z by 30°.
    assert np.isclose(grasp_loss(tilted, target, "geodesic", equivalents=eq, yaw_free=everything).item(),
                      np.radians(30), atol=1e-3)
    assert np.isclose(grasp_loss(tilted, target, "euclidean", equivalents=eq, yaw_free=everything).item(),
                      2 * np.sin(np.radians(15)), atol=1e-3)


def test_six_d_and_matrix_to_quaternion():
    r = Rotation.random(100, random_state=6)
    m = torch.from_numpy(r.as_matrix())
    q = matrix_to_quaternion(m).numpy()
    assert np.allclose(geodesic_deg(q, r.as_quat(scalar_first=True)), 0.0, atol=1e-4)
    sixd = torch.cat([m[:, :, 0], m[:, :, 1]], 1) * 3.0
    assert torch.allclose(sixd_to_matrix(sixd), m, atol=1e-9)
    x = torch.randn(16, 6, requires_grad=True)
    loss = grasp_loss(x, quats(16, 7).float(), "geodesic", head="6d")
    loss.backward()
    assert torch.isfinite(x.grad).all()


def test_unknown_loss_is_refused():
    try:
        grasp_loss(torch.zeros(1, 4), torch.zeros(1, 4), "cosine")
    except ValueError as exc:
        assert "cosine" in str(exc)
    else:
        raise AssertionError("accepted an unknown loss")
