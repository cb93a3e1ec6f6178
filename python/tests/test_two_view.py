"""two_view and QANet from Python give what the CLI prints, to the bit or to 1e-9."""

import json
import subprocess

import numpy as np
import pytest

import depthmine

from conftest import REPO, run

EXAMPLE = REPO / "examples" / "two_view_matches.json"


def test_reproduces_the_cli_two_view_json(depthmine_bin):
    cli = json.loads(run(depthmine_bin, "two-view", "--matches", EXAMPLE, "--json"))
    m, w, h = depthmine.read_matches(EXAMPLE)
    r = depthmine.two_view(m, w, h)
    assert r.ok and cli["status"] == "ok"
    R, t = r.cam2_from_cam1
    assert np.abs(R - np.array(cli["cam2_from_cam1"]["rotation"])).max() <= 1e-9
    assert np.abs(t - np.array(cli["cam2_from_cam1"]["translation"])).max() <= 1e-9
    assert abs(r.focal_px - cli["focal_px"]) <= 1e-9 * cli["focal_px"]
    assert r.focal_observable == cli["focal_observable"]
    assert r.inliers.tolist() == cli["inliers"]
    xyz = np.array([p["xyz_cam1"] for p in cli["points"]])
    assert r.points.shape == xyz.shape and np.abs(r.points - xyz).max() <= 1e-9
    assert np.abs(r.cues["sampson_px"] - np.array([p["sampson_px"] for p in cli["points"]])).max() <= 1e-9
    assert np.abs(r.fundamental - np.array(cli["fundamental"])).max() <= 1e-9


def test_pose_refinement_option_matches_the_cli_flag(depthmine_bin):
    m, w, h = depthmine.read_matches(EXAMPLE)
    cli = json.loads(run(depthmine_bin, "two-view", "--matches", EXAMPLE, "--json", "--no-pose-refinement"))
    r = depthmine.two_view(m, w, h, pose_refinement=False)
    assert abs(r.focal_px - cli["focal_px"]) <= 1e-9 * cli["focal_px"]
    refined = depthmine.two_view(m, w, h)
    # The example's true focal length is 554.26 px; the refinement moves the estimate.
    assert refined.focal_px != r.focal_px


def test_options_reach_the_reconstruction(depthmine_bin):
    m, w, h = depthmine.read_matches(EXAMPLE)
    cli = json.loads(run(depthmine_bin, "two-view", "--matches", EXAMPLE, "--json", "--policy", "strict"))
    r = depthmine.two_view(m, w, h, policy="strict")
    assert r.status == cli["status"]
    if not r.ok:
        assert r.rejection == cli["reason_code"] and r.reason == cli["reason"]
    few = depthmine.two_view(m[:5], w, h)
    assert few.status == "rejected" and few.rejection


def test_bad_matches_and_options_raise_not_crash():
    m, w, h = depthmine.read_matches(EXAMPLE)
    for bad in [np.zeros((4, 3)), np.zeros(4), [["a", "b", "c", "d"]]]:
        with pytest.raises((depthmine.DepthmineError, ValueError)):
            depthmine.two_view(bad, w, h)
    nan = m.copy()
    nan[0, 0] = np.nan
    with pytest.raises(depthmine.DepthmineError, match="NaN"):
        depthmine.two_view(nan, w, h)
    with pytest.raises(depthmine.DepthmineError, match="policy"):
        depthmine.two_view(m, w, h, policy="lenient")
    with pytest.raises(depthmine.DepthmineError, match="threshold"):
        depthmine.two_view(m, w, h, threshold_px=-1.0)
    with pytest.raises(depthmine.DepthmineError):
        depthmine.two_view(m, 0, 0)
    with pytest.raises(depthmine.DepthmineError, match="missing.json"):
        depthmine.read_matches(REPO / "missing.json")


def test_qanet_scores_equal_the_cli_scores(depthmine_bin, tmp_path):
    m, w, h = depthmine.read_matches(EXAMPLE)
    results = [depthmine.two_view(m, w, h, seed=s, threshold_px=t) for s, t in [(0, 1.0), (1, 2.0), (2, 0.5)]]
    results = [r for r in results if r.ok]
    assert results
    data = tmp_path / "set.jsonl"
    data.write_text("".join(r.record + "\n" for r in results))
    out = tmp_path / "scored.jsonl"
    run(depthmine_bin, "qanet", "score", "--data", data, "--out", out)
    cli = [json.loads(line)["qanet_score"] for line in out.read_text().splitlines()]
    qanet = depthmine.QANet.default()
    assert qanet.score(results) == cli
    assert qanet.score([json.loads(r.record) for r in results]) == cli
    assert len(qanet.sha256) == 64
    with pytest.raises(depthmine.DepthmineError, match="record 0"):
        qanet.score(["{}"])
    with pytest.raises(depthmine.DepthmineError, match="rejected"):
        qanet.score([depthmine.two_view(m[:5], w, h)])
