"""The exports, read by the tools they are for: pycolmap and webdataset."""

import csv
import json
import pickle

import numpy as np
import pytest

from conftest import run


def test_pycolmap_reads_the_colmap_model_with_the_same_pose_focal_and_points(depthmine_bin, demo_dataset, tmp_path):
    pycolmap = pytest.importorskip("pycolmap")
    # Two frames of the demo's rendered "general" clip, 10 frames apart.
    rgb = demo_dataset / "clips" / "general" / "rgb"
    a, b = rgb / "0000.png", rgb / "0010.png"
    model = tmp_path / "model"
    report = json.loads(run(depthmine_bin, "reconstruct", a, b, "--json", "--colmap", model))
    assert report["status"] == "ok"
    rec = pycolmap.Reconstruction(str(model))
    assert rec.num_images() == 2 and rec.num_points3D() == report["num_in_front"]
    (camera,) = rec.cameras.values()
    assert camera.model.name == "SIMPLE_PINHOLE"
    assert abs(camera.params[0] - report["focal_px"]) <= 1e-9 * report["focal_px"]
    images = {im.name: im for im in rec.images.values()}
    pose = images[b.name].cam_from_world
    pose = pose() if callable(pose) else pose
    P = pose.matrix()
    R = np.array(report["cam2_from_cam1"]["rotation"])
    t = np.array(report["cam2_from_cam1"]["translation"])
    # Rotation angle between the two rotations < 1e-6 rad; the same translation direction.
    cos = (np.trace(P[:, :3] @ R.T) - 1) / 2
    assert np.arccos(np.clip(cos, -1, 1)) < 1e-6
    assert np.dot(P[:, 3], t) / np.linalg.norm(P[:, 3]) > 1 - 1e-12
    xyz = np.array(sorted(p.xyz.tolist() for p in rec.points3D.values()))
    ours = np.array(sorted(p["xyz_cam1"] for p in report["points"] if p["in_front"]))
    assert np.abs(xyz - ours).max() < 1e-9


def test_webdataset_yields_every_image_once_with_its_pairs(depthmine_bin, demo_dataset, tmp_path):
    wds = pytest.importorskip("webdataset")
    out = tmp_path / "shards"
    run(depthmine_bin, "export", demo_dataset, "--webdataset", out, "--samples-per-shard", "16")
    shards = sorted(str(p) for p in out.glob("shard-*.tar"))
    rows = list(csv.reader(open(demo_dataset / "index.csv")))
    assert len(shards) == (len(rows) + 15) // 16
    seen = {}
    for sample in wds.WebDataset(shards, shardshuffle=False).decode():
        assert sample["__key__"] not in seen
        seen[sample["__key__"]] = sample
    assert len(seen) == len(rows)
    for image_rel, annotation_rel in rows:
        key = image_rel[len("images/") :].rsplit(".", 1)[0]
        s = seen[key]
        assert np.array_equal(s["npy"], np.load(demo_dataset / annotation_rel))
        assert s["json"]["image_path"] == image_rel
        # webdataset decodes .jpg with Pillow where it is installed, else leaves the bytes.
        if isinstance(s["jpg"], bytes):
            assert s["jpg"] == (demo_dataset / image_rel).read_bytes()
        else:
            assert np.asarray(s["jpg"]).shape[-1] == 3


def test_hugging_face_datasets_loads_the_shards_as_a_webdataset(depthmine_bin, demo_dataset, tmp_path):
    datasets = pytest.importorskip("datasets")
    out = tmp_path / "shards"
    run(depthmine_bin, "export", demo_dataset, "--webdataset", out, "--samples-per-shard", "16")
    shards = sorted(str(p) for p in out.glob("shard-*.tar"))
    ds = datasets.load_dataset("webdataset", data_files={"train": shards}, split="train", cache_dir=str(tmp_path / "hf"))
    rows = list(csv.reader(open(demo_dataset / "index.csv")))
    assert len(ds) == len(rows)
    by_path = {row["json"]["image_path"]: row for row in ds}
    for image_rel, annotation_rel in rows:
        assert np.array_equal(np.asarray(by_path[image_rel]["npy"], dtype=np.float32), np.load(demo_dataset / annotation_rel))


def test_youtube3d_pickles_load_as_the_npy_arrays(depthmine_bin, demo_dataset, tmp_path):
    out = tmp_path / "pkl"
    run(depthmine_bin, "export", demo_dataset, "--youtube3d-pkl", out)
    rows = list(csv.reader(open(demo_dataset / "index.csv")))
    prows = list(csv.reader(open(out / "index.csv")))
    assert [r[0] for r in rows] == [r[0] for r in prows]
    for (_, annotation), (_, pkl) in zip(rows, prows):
        with open(out / pkl, "rb") as f:
            a = pickle.load(f)
        assert np.array_equal(a, np.load(demo_dataset / annotation)) and a.dtype == np.float32
