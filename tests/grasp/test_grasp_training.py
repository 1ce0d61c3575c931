"""Training, checkpoints, evaluation, prediction and the grasp CLI on tiny models."""

import json
import subprocess
import sys

import numpy as np
import pytest
import torch

from gripsense.cli import main
from gripsense.errors import ConfigError, InputError
from gripsense.grasp import GraspPrediction, predict_grasp
from gripsense.grasp.checkpoint import load_checkpoint
from gripsense.grasp.evaluate import evaluate_model
from gripsense.grasp.predict import predict_orientations, shipped_checkpoint
from gripsense.grasp.rotations import to_rotation
from gripsense.grasp.train import TrainConfig, train

from grasp_testdata import box_dataset

torch.set_num_threads(1)
TINY = dict(width=0.125, batch_size=16, eval_every=5)


@pytest.fixture(scope="module")
def split():
    data = box_dataset(24, 64, seed=3).augment((-20, -10, 0, 10, 20))
    return data.split(0.25, seed=0)


@pytest.fixture(scope="module")
def trained(split, tmp_path_factory):
    out = tmp_path_factory.mktemp("run")
    result = train(TrainConfig(architecture="pointnet", epochs=25, **TINY), *split, out_dir=out,
                   progress=lambda s: None)
    return result, out


def test_training_learns_the_box_yaw(trained, split):
    result, out = trained
    first, last = result.history[0]["train_loss"], result.history[-1]["train_loss"]
    assert last < 0.6 * first
    untrained = train(TrainConfig(architecture="pointnet", epochs=1, lr=1e-9, **TINY), *split, progress=lambda s: None)
    assert result.errors["mean_deg"] < 0.7 * untrained.errors["mean_deg"]
    assert (out / "model.pt").is_file() and (out / "loss.png").stat().st_size > 1000
    history = json.loads((out / "history.json").read_text())
    assert len(history["history"]) == 25


def test_checkpoint_round_trip_predicts_the_same(trained, split):
    result, out = trained
    model = load_checkpoint(out / "model.pt")
    again = evaluate_model(model, split[1])
    assert np.isclose(again.mean_deg, result.errors["mean_deg"], atol=1e-3)
    assert model.record["train"]["architecture"] == "pointnet"


def test_every_combination_trains_a_step(split):
    train_set, test_set = split
    for arch in ("pointnet2", "pointnet2-msg"):
        for head, loss, variant, symmetric in (("quat", "euclidean", "A", False), ("6d", "geodesic", "B", True)):
            r = train(TrainConfig(architecture=arch, head=head, loss=loss, variant=variant, symmetric=symmetric,
                                  epochs=1, **TINY), train_set, test_set, progress=lambda s: None)
            assert np.isfinite(r.history[0]["train_loss"]) and np.isfinite(r.errors["mean_deg"])


def test_predict_grasp_with_a_checkpoint_and_with_pca(trained, split):
    _, out = trained
    cloud = split[1].points[0]
    p = predict_grasp(cloud, out / "model.pt")
    assert isinstance(p, GraspPrediction) and p.source == "pointnet"
    assert np.isclose(np.linalg.norm(p.quaternion_wxyz), 1.0) and p.quaternion_wxyz[0] >= 0
    assert p.position_m.shape == (3,)
    pca = predict_grasp(cloud, "pca")
    assert pca.source == "pca"
    m = to_rotation(pca.quaternion_wxyz).as_matrix()
    assert np.allclose(m[:, 2], [0, 0, -1])
    assert set(p.to_dict()) == {"quaternion", "position", "quaternion_wxyz", "position_m", "source", "closing_width_m",
                                "adjustments"}
    # Whatever the network says, the jaws never close across more than they can take.
    assert p.closing_width_m <= 0.09


def test_default_model_is_the_shipped_checkpoint_or_pca(monkeypatch, split):
    monkeypatch.delenv("GRIPSENSE_GRASP_CHECKPOINT", raising=False)
    cloud = split[1].points[0]
    p = predict_grasp(cloud)
    shipped = shipped_checkpoint()
    if shipped is None:
        assert p.source == "pca"
    else:
        # The shipped checkpoint is a hybrid: its gate says who decides this cloud.
        gate = load_checkpoint(shipped).gate
        choice = gate.choose(cloud) if gate is not None else "network"
        assert p.source == {"network": "pointnet2"}.get(choice, choice)
        assert p.source == predict_grasp(cloud, shipped).source
    monkeypatch.setenv("GRIPSENSE_GRASP_CHECKPOINT", "pca")
    assert predict_grasp(split[1].points[0]).source == "pca"


def test_bad_checkpoints_and_clouds_are_refused(tmp_path, trained):
    with pytest.raises(ConfigError, match="no such file"):
        predict_grasp(np.random.default_rng(0).normal(size=(100, 3)), tmp_path / "none.pt")
    (tmp_path / "bad.pt").write_bytes(b"garbage")
    with pytest.raises(ConfigError, match="unreadable"):
        load_checkpoint(tmp_path / "bad.pt")
    payload = torch.load(trained[1] / "model.pt", weights_only=True)
    payload["model"]["width"] = 0.5
    torch.save(payload, tmp_path / "mismatch.pt")
    with pytest.raises(ConfigError, match="does not match"):
        load_checkpoint(tmp_path / "mismatch.pt")
    with pytest.raises(InputError, match="NaN"):
        predict_grasp(np.full((100, 3), np.nan), "pca")
    with pytest.raises(InputError, match="only 3 points"):
        predict_grasp(np.zeros((3, 3)), "pca")


def test_cli_predict_json_and_errors(tmp_path, trained, split, capsys):
    cloud = tmp_path / "cloud.npy"
    np.save(cloud, split[1].points[0].astype(np.float64))
    assert main(["grasp", "predict", "--cloud", str(cloud), "--checkpoint", str(trained[1] / "model.pt"), "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert len(out["quaternion"]) == 4 and len(out["position"]) == 3 and out["source"] == "pointnet"
    assert main(["grasp", "predict", "--cloud", str(tmp_path / "missing.npy")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "missing.npy" in err


def test_cli_train_eval_and_table1_reduced(tmp_path, capsys):
    data = box_dataset(12, 64, seed=5).augment((-10, 0, 10))
    path = data.save(tmp_path / "d.npz")
    assert main(["grasp", "train", "--dataset", str(path), "--out", str(tmp_path / "r"), "--arch", "pointnet",
                 "--epochs", "2", "--width", "0.125", "--batch-size", "8"]) == 0
    assert "test error" in capsys.readouterr().out
    assert main(["grasp", "eval", "--dataset", str(path), "--checkpoint", str(tmp_path / "r" / "model.pt"),
                 "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["samples"] == 6  # 2 of 12 captures, 3 copies each
    assert main(["grasp", "table1", "--dataset", str(path), "--out", str(tmp_path / "t"), "--epochs", "1",
                 "--width", "0.0625", "--batch-size", "8"]) == 0
    text = capsys.readouterr().out
    assert "euclidean" in text and "geodesic" in text and "29.6" in text
    assert (tmp_path / "t" / "loss_curves.png").is_file()
    assert len(json.loads((tmp_path / "t" / "table1.json").read_text())) == 8


def test_torchrun_two_processes_train_one_model(tmp_path):
    data = box_dataset(8, 32, seed=6)
    path = data.save(tmp_path / "d.npz")
    gripsense = tmp_path / "gripsense_entry.py"   # torchrun runs a script: the CLI's entry point
    gripsense.write_text("import sys\nfrom gripsense.cli import main\nsys.exit(main())\n")
    cmd = [sys.executable, "-m", "torch.distributed.run", "--nproc_per_node=2", "--master_port=29517", str(gripsense),
           "grasp", "train", "--dataset", str(path), "--out", str(tmp_path / "ddp"), "--arch", "pointnet",
           "--epochs", "2", "--width", "0.125", "--batch-size", "6", "--threads", "1", "--device", "cpu"]
    done = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr[-2000:]
    record = load_checkpoint(tmp_path / "ddp" / "model.pt").record
    assert record["world_size"] == 2


def test_init_continues_from_a_checkpoint_and_refuses_another_network(trained, split, tmp_path):
    _, out = trained
    train(TrainConfig(architecture="pointnet", epochs=1, lr=1e-9, init=str(out / "model.pt"), **TINY),
          *split, out_dir=tmp_path, progress=lambda s: None)
    # the weights are the checkpoint's, an epoch at lr 1e-9 later. (Its errors are not compared: that
    # epoch still moves the BatchNorm running statistics, which moved the held-out mean by 4 deg once
    # the environment's packages changed, 31.8 to 27.4 deg, on the last stop's code too.)
    start = dict(load_checkpoint(out / "model.pt").network.named_parameters())
    cont = dict(load_checkpoint(tmp_path / "model.pt").network.named_parameters())
    assert start.keys() == cont.keys()
    for name, w in start.items():
        assert torch.allclose(cont[name], w, atol=1e-5), name
    train(TrainConfig(architecture="pointnet", epochs=1, lr=1e-9, **TINY), *split, out_dir=tmp_path / "fresh",
          progress=lambda s: None)
    fresh = dict(load_checkpoint(tmp_path / "fresh" / "model.pt").network.named_parameters())
    assert any(not torch.allclose(fresh[n], w, atol=1e-5) for n, w in start.items()), "without --init: other weights"
    with pytest.raises(ConfigError, match="differs"):
        train(TrainConfig(architecture="pointnet2", epochs=1, init=str(out / "model.pt"), **TINY), *split,
              progress=lambda s: None)


def test_yaw_jitter_turns_each_cloud_and_its_label_together(split):
    from gripsense.grasp.annotate import closing_yaw
    from gripsense.grasp.dataset import normalise
    from gripsense.grasp.rotations import symmetric_error_deg
    from gripsense.grasp.train import _yaw_jittered

    data = split[0].subset(np.arange(6))
    data.yaw_order[:2] = 0   # as if round: the rule's base-frame yaw stays
    points = torch.from_numpy(normalise(data.points)[0])
    equivalents = torch.from_numpy(data.equivalents()).float()
    turned, turned_eq = _yaw_jittered(points, equivalents, torch.from_numpy(data.yaw_order != 0),
                                      torch.Generator().manual_seed(0))
    def distances(x):
        x = x.double()
        return ((x[:, :, None] - x[:, None]) ** 2).sum(-1)
    assert torch.allclose(distances(turned), distances(points), atol=1e-5)
    assert torch.allclose(turned[..., 2], points[..., 2])
    for i in range(len(data)):
        p, t = points[i].double().numpy(), turned[i].double().numpy()
        theta = np.arctan2((p[:, 0] * t[:, 1] - p[:, 1] * t[:, 0]).sum(), (p[:, :2] * t[:, :2]).sum())
        label = turned_eq[i, 0].double().numpy()
        if data.yaw_order[i] == 0:
            assert abs(theta) < 1e-6 and np.allclose(label, data.quaternion[i], atol=1e-6)
            continue
        assert abs(theta) > 1e-3
        moved = data.rotated(np.degrees(theta)).quaternion[i]
        assert symmetric_error_deg(label, moved, data.yaw_order[i])[0] < 1e-3
        assert abs(np.cos(2 * (closing_yaw(label) - closing_yaw(data.quaternion[i]) - theta))) > 1 - 1e-6


def test_yaw_jitter_trains_and_needs_the_symmetric_loss(split):
    r = train(TrainConfig(architecture="pointnet2", symmetric=True, yaw_jitter=True, epochs=1, **TINY), *split,
              progress=lambda s: None)
    assert np.isfinite(r.history[0]["train_loss"])
    with pytest.raises(InputError, match="--symmetric"):
        train(TrainConfig(architecture="pointnet", yaw_jitter=True, epochs=1, **TINY), *split, progress=lambda s: None)


def test_footprint_frame_turns_the_grasp_with_the_cloud(split):
    from gripsense.grasp.dataset import normalise
    from gripsense.grasp.footprint import footprint_yaw, turn_points
    from gripsense.grasp.losses import geodesic_angle, quat_multiply
    from gripsense.grasp.models import ModelConfig, build_model

    torch.manual_seed(0)
    points = torch.from_numpy(normalise(split[1].points[:8])[0])
    yaw = footprint_yaw(points)
    # A turn that keeps every footprint axis inside (-90°, 90°], so the frame turns with it.
    turn = 0.5 * (torch.pi / 2 - yaw.abs()).min()
    assert turn > 0.01
    for head in ("quat", "6d"):
        from gripsense.grasp.losses import output_to_quaternion
        net = build_model(ModelConfig("pointnet2", head, points.shape[1], 0.125, input_frame="footprint")).eval()
        base = build_model(ModelConfig("pointnet2", head, points.shape[1], 0.125)).eval()
        base.load_state_dict(net.state_dict())
        with torch.no_grad():
            q = output_to_quaternion(net(points), head)
            q_turned = output_to_quaternion(net(turn_points(points, torch.full((8,), float(turn)))), head)
            q_base_turned = output_to_quaternion(base(turn_points(points, torch.full((8,), float(turn)))), head)
        about_z = torch.tensor([float(torch.cos(turn / 2)), 0.0, 0.0, float(torch.sin(turn / 2))])
        # Equivariant: the grasp turns with the cloud, which the base-frame network does not do.
        assert geodesic_angle(q_turned, quat_multiply(about_z, q)).max() < 1e-3
        assert geodesic_angle(q_base_turned, quat_multiply(about_z, q)).max() > 1e-2


def test_bfloat16_inference_is_as_accurate_as_float32(trained, split):
    from gripsense.grasp.rotations import symmetric_error_deg

    model = load_checkpoint(trained[1] / "model.pt")
    test = split[1]
    full = predict_orientations(model, test.points, canonical=False, bf16=False)
    half = predict_orientations(model, test.points, canonical=False, bf16=True)
    assert not np.array_equal(full, half)
    errors = [symmetric_error_deg(q, test.quaternion, test.yaw_order).mean() for q in (full, half)]
    assert abs(errors[1] - errors[0]) < 0.1 * errors[0] + 0.5


def test_bench_grasp_prints_every_section_and_the_shipped_checkpoint_beats_the_paper(capsys):
    import re

    assert main(["bench", "grasp", "--skip-training", "--repeats", "1", "--allocator", "default",
                 "--threads", "1"]) == 0
    out = capsys.readouterr().out
    assert out.count("identical groups") == 2
    for name in ("popular PointNet++ SSG", "ours SSG, folded, bf16", "shipped checkpoint"):
        assert re.search(re.escape(name) + r".*\d+\.\d+", out), name
    # Symmetric-aware mean on 300 fresh synthetic samples: below the paper's best 5.8°, and
    # below the analytic PCA grasp's.
    pca = float(re.search(r"PCA grasp:.*symmetric\s+([\d.]+)°", out).group(1))
    net = float(re.search(r"pointnet2_default\.pt:.*symmetric\s+([\d.]+)°", out).group(1))
    assert net < 5.8 and net < pca
