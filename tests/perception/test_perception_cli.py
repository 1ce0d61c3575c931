"""The perception commands end to end: synthetic frame -> cloud file -> vacuum-check JSON, and errors."""

import json

import numpy as np

from gripsense.cli import main


def test_cloud_then_vacuum_check_json_and_plot(tmp_path, capsys, monkeypatch):
    monkeypatch.delenv("GRIPSENSE_DETECTOR", raising=False)
    cloud = tmp_path / "box.ply"
    assert main(["perception", "cloud", "synthetic:box:3", "--out", str(cloud), "--voxel", "0.002"]) == 0
    capsys.readouterr()
    plot = tmp_path / "fig.png"
    assert main(["vacuum-check", "--cloud", str(cloud), "--json", "--plot", str(plot)]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["suitable"] is True and out["diameter_m"] > 0.08
    assert {"suitable", "diameter_m", "grasp_point", "normal", "planes"} <= set(out)
    assert plot.stat().st_size > 10_000


def test_paper_flag_runs_the_paper_algorithm_on_a_ring(tmp_path, capsys):
    t = np.linspace(0, 2 * np.pi, 4000)
    ring = np.c_[0.04 * np.cos(t), 0.04 * np.sin(t), np.zeros_like(t)]
    np.save(tmp_path / "ring.npy", ring)
    assert main(["vacuum-check", "--cloud", str(tmp_path / "ring.npy"), "--json", "--paper"]) == 0
    assert json.loads(capsys.readouterr().out)["suitable"] is True
    assert main(["vacuum-check", "--cloud", str(tmp_path / "ring.npy"), "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["suitable"] is False


def test_bad_inputs_are_one_line_errors(tmp_path, capsys):
    np.save(tmp_path / "flat.npy", np.zeros((5, 2)))
    assert main(["vacuum-check", "--cloud", str(tmp_path / "flat.npy")]) == 2
    err = capsys.readouterr().err
    assert err.startswith("gripsense: error:") and err.count("\n") == 1 and "N x 3" in err
    assert main(["vacuum-check", "--cloud", str(tmp_path / "flat.npy"), "--param", "ransac_distance_m=-1"]) == 2
    assert "must be positive" in capsys.readouterr().err
    np.save(tmp_path / "few.npy", np.zeros((3, 3)))
    assert main(["vacuum-check", "--cloud", str(tmp_path / "few.npy")]) == 0
    assert "no object found" in capsys.readouterr().out
    assert main(["camera", "capture", "--out", str(tmp_path / "x.npz")]) == 3     # no D435i here
    assert "no RealSense camera" in capsys.readouterr().err
    assert main(["detector", "predict", str(tmp_path / "x.png"), "--checkpoint", str(tmp_path / "none.pt")]) == 2
    assert "does not exist" in capsys.readouterr().err


def test_capture_synthetic_frames_and_make_a_dataset(tmp_path, capsys):
    assert main(["camera", "capture", "--source", "synthetic:ball:1", "--out", str(tmp_path / "f.npz"),
                 "--count", "2"]) == 0
    assert (tmp_path / "f_0000.npz").is_file() and (tmp_path / "f_0001.npz").is_file()
    assert main(["dataset", "synth-detection", str(tmp_path / "ds"), "--images", "1", "--val", "1"]) == 0
    doc = json.loads((tmp_path / "ds" / "val" / "annotations.json").read_text())
    assert len(doc["images"]) == 1 and len(doc["categories"]) == 5
