"""YouTube3D and DIW datasets: every sample equals the files on disk, through a DataLoader
with worker processes, and bad files raise DepthmineError."""

import csv
import os

import numpy as np
import pytest

import depthmine


def npy_payload(path):
    """The data bytes of a version-1 .npy file (after its header)."""
    raw = open(path, "rb").read()
    assert raw[:6] == b"\x93NUMPY" and raw[6] == 1
    header_len = int.from_bytes(raw[8:10], "little")
    return raw[10 + header_len :]


def test_every_sample_matches_the_npy_bytes_through_a_dataloader(demo_dataset):
    torch = pytest.importorskip("torch")
    ds = depthmine.YouTube3D(demo_dataset)
    rows = list(csv.reader(open(demo_dataset / "index.csv")))
    assert len(ds) == len(rows) > 0
    assert isinstance(ds, torch.utils.data.Dataset)
    loader = torch.utils.data.DataLoader(ds, batch_size=4, num_workers=2, collate_fn=depthmine.collate_pairs)
    seen = 0
    for images, pairs in loader:
        assert len(images) == len(pairs) <= 4
        for image, p in zip(images, pairs):
            image_rel, annotation_rel = rows[seen]
            a = p.numpy()
            assert a.dtype == np.float32 and a.shape[0] == 5
            assert a.tobytes() == npy_payload(demo_dataset / annotation_rel), annotation_rel
            assert np.array_equal(a, np.load(demo_dataset / annotation_rel))
            record = ds.record(seen)
            assert record["image_path"] == image_rel
            assert tuple(image.shape) == (record["height"], record["width"], 3) and image.dtype == torch.uint8
            seen += 1
    assert seen == len(rows)


def test_works_without_torch_as_a_plain_sequence(demo_dataset):
    ds = depthmine.YouTube3D(demo_dataset, transform=lambda image, pairs: (image.shape, pairs.shape[1]))
    shape, n = ds[-1]
    assert len(shape) == 3 and n > 0
    with pytest.raises(IndexError):
        ds[len(ds)]


def test_diw_csv_gives_one_pair_per_image_in_the_shared_convention(demo_dataset, tmp_path):
    image_rel = next(csv.reader(open(demo_dataset / "index.csv")))[0]
    h, w = depthmine.YouTube3D(demo_dataset)[0][0].shape[:2]
    (tmp_path / "diw.csv").write_text(f"{image_rel}\n10,20,30,40,>,{w},{h}\n")
    ds = depthmine.DIW(tmp_path / "diw.csv", image_root=demo_dataset)
    image, pairs = ds[0]
    assert image.shape == (h, w, 3)
    # 1-indexed pixel p → (p − 0.5) / size; '>' means A is farther (+1).
    expected = np.array([[9.5 / h], [19.5 / w], [29.5 / h], [39.5 / w], [1.0]], dtype=np.float32)
    assert np.array_equal(pairs, expected)
    with pytest.raises(depthmine.DepthmineError, match="diw.csv"):
        (tmp_path / "diw.csv").write_text(f"{image_rel}\n10,20,30,40,?,{w},{h}\n")
        depthmine.DIW(tmp_path / "diw.csv", image_root=demo_dataset)


def test_malformed_npy_and_escaping_index_paths_raise(tmp_path):
    bad = tmp_path / "bad.npy"
    bad.write_bytes(b"\x93NUMPY\x01\x00\x10\x00{'descr': '<f4'")
    with pytest.raises(depthmine.DepthmineError, match="bad.npy"):
        depthmine.read_annotation(bad)
    big = tmp_path / "big.npy"
    header = b"{'descr': '<f4', 'fortran_order': False, 'shape': (5, 1000000000000), }"
    header += b" " * (63 - len(header) % 64) + b"\n"
    big.write_bytes(b"\x93NUMPY\x01\x00" + len(header).to_bytes(2, "little") + header + b"\x00" * 20)
    with pytest.raises(depthmine.DepthmineError, match="big.npy"):
        depthmine.read_annotation(big)
    (tmp_path / "index.csv").write_text("../outside.jpg,a.npy\n")
    with pytest.raises(depthmine.DepthmineError, match="index.csv"):
        depthmine.YouTube3D(tmp_path)
    with pytest.raises(depthmine.DepthmineError):
        depthmine.YouTube3D(tmp_path / "missing")


def test_whdr_counts_disagreeing_pairs():
    depth = np.arange(12, dtype=np.float32).reshape(3, 4)  # farther to the right and down
    # A right of B (farther) labelled +1: agrees; A left of B labelled +1: disagrees.
    pairs = np.array([[0.5, 0.5], [0.9, 0.1], [0.5, 0.5], [0.1, 0.9], [1.0, 1.0]], dtype=np.float32)
    assert depthmine.whdr(depth, pairs) == 50.0
    with pytest.raises(depthmine.DepthmineError):
        depthmine.whdr(depth, pairs[:4])
    with pytest.raises(depthmine.DepthmineError, match="outside"):
        depthmine.whdr(depth, pairs * 2)
