"""YT_Col: the frame pairs a depthmine run planned, reconstructed by off-the-shelf COLMAP
through pycolmap, written as depthmine reconstruction records (`depthmine mine
--reconstructions` then samples the point pairs exactly as for its own reconstructions).

Per pair, COLMAP's components with their defaults: SIFT extraction and matching, two-view
geometry (E/F/H with LO-RANSAC) and its pose, triangulation of the inlier matches with the
incremental mapper's filters (positive depth, triangulation angle ≥ 1.5°, reprojection
error ≤ 4 px), then bundle adjustment of both poses, the points and the intrinsics of a shared
SIMPLE_RADIAL camera (focal prior 1.2 × the long side, as COLMAP's image reader sets it), and
the same filters again. Coordinates are converted from COLMAP's pixel convention (the top-left
pixel's centre at 0.5) to depthmine's (at 0).
"""
import json
import math
from pathlib import Path

MIN_TRI_ANGLE_DEG = 1.5  # IncrementalMapperOptions.filter_min_tri_angle
MAX_REPROJ_PX = 4.0  # IncrementalMapperOptions.filter_max_reproj_error
MIN_MATCHES = 30  # depthmine mine's --min-matches default, so both sides try the same pairs


def read_video_frames(path, needed, size):
    """The needed frames (0-based decode order, as depthmine counts them) of a video file, gray uint8 at `size`."""
    import cv2
    import numpy as np

    cap = cv2.VideoCapture(str(path))
    frames, k, wanted = {}, 0, set(needed)
    while wanted - frames.keys():
        ok, img = cap.read()
        if not ok:
            break
        if k in wanted:
            gray = cv2.cvtColor(img, cv2.COLOR_BGR2GRAY)
            if (gray.shape[1], gray.shape[0]) != size:
                gray = cv2.resize(gray, size, interpolation=cv2.INTER_AREA)
            frames[k] = np.ascontiguousarray(gray)
        k += 1
    cap.release()
    return frames


def read_frames(input_dir, needed, size):
    """The needed frames of an input, as gray uint8 at `size`: an image folder (a TUM-style folder
    reads rgb/) or a video file."""
    import cv2
    import numpy as np

    root = Path(input_dir)
    if root.is_file():
        return read_video_frames(root, needed, size)
    folder = root / "rgb" if (root / "rgb").is_dir() else root
    files = sorted(p for p in folder.iterdir() if p.suffix.lower() in {".png", ".jpg", ".jpeg"})
    frames = {}
    for k in needed:
        img = cv2.imread(str(files[k]), cv2.IMREAD_GRAYSCALE)
        if (img.shape[1], img.shape[0]) != size:
            img = cv2.resize(img, size, interpolation=cv2.INTER_AREA)
        frames[k] = np.ascontiguousarray(img)
    return frames


class Colmap:
    def __init__(self):
        import pycolmap

        self.p = pycolmap
        opts = pycolmap.FeatureExtractionOptions()
        opts.num_threads = 1
        self.extractor = pycolmap.FeatureExtractor.create(opts, pycolmap.Device.cpu)
        mopts = pycolmap.FeatureMatchingOptions()
        mopts.num_threads = 1
        self.matcher = pycolmap.FeatureMatcher.create(mopts, pycolmap.Device.cpu)
        self.geometry_options = pycolmap.TwoViewGeometryOptions()

    def features(self, gray):
        import numpy as np

        kp, desc = self.extractor.extract_from_uint8_array(gray)
        xy = np.array([[k.x, k.y] for k in kp], dtype=np.float64).reshape(-1, 2)
        return kp, desc, xy

    def reconstruct(self, fa, fb, size):
        """A record dict (without sequence/frames) or the reason the pair failed."""
        import numpy as np

        p = self.p
        w, h = size
        matches = self.matcher.match(fa[0], fa[1], fb[0], fb[1])
        if len(matches) < MIN_MATCHES:
            return "too_few_matches"
        cam = p.Camera(model="SIMPLE_RADIAL", width=w, height=h, params=[1.2 * max(w, h), w / 2, h / 2, 0.0])
        xa, xb = fa[2], fb[2]
        g = p.estimate_two_view_geometry(cam, xa, cam, xb, matches, self.geometry_options)
        if len(g.inlier_matches) < 8 or not p.estimate_two_view_geometry_pose(cam, xa, cam, xb, g):
            return "two_view_failed"
        rec = p.Reconstruction()
        cam.camera_id = 1
        rec.add_camera_with_trivial_rig(cam)
        rec.add_image_with_trivial_frame(p.Image(name="a", keypoints=xa, camera_id=1, image_id=1), p.Rigid3d())
        rec.add_image_with_trivial_frame(p.Image(name="b", keypoints=xb, camera_id=1, image_id=2), g.cam2_from_cam1)
        P1 = np.hstack([np.eye(3), np.zeros((3, 1))])
        P2 = g.cam2_from_cam1.matrix()
        na, nb = cam.cam_from_img(xa), cam.cam_from_img(xb)
        for i, j in g.inlier_matches:
            X = p.triangulate_point(P1, P2, na[i], nb[j])
            if X is not None:
                rec.add_point3D(X, p.Track([p.TrackElement(1, int(i)), p.TrackElement(2, int(j))]))
        filter_points(rec, p)
        if rec.num_points3D() < 8:
            return "too_few_points"
        config = p.BundleAdjustmentConfig()
        config.add_image(1)
        config.add_image(2)
        config.fix_gauge(p.BundleAdjustmentGauge.TWO_CAMS_FROM_WORLD)
        ba = p.BundleAdjustmentOptions()
        ba.print_summary = False
        p.create_default_bundle_adjuster(ba, config, rec).solve()
        filter_points(rec, p)
        if rec.num_points3D() < 8:
            return "too_few_points"
        return record_of(rec, p, len(matches), size)


def cam_from_world(image):
    c = image.cam_from_world
    return c() if callable(c) else c


def point_geometry(rec, point):
    """Per observation (image id, point2D index, depth, reprojection error px), and the triangulation angle."""
    import numpy as np

    obs, centers = [], []
    for el in point.track.elements:
        image = rec.image(el.image_id)
        pose = cam_from_world(image)
        xc = pose * point.xyz
        cam = rec.camera(image.camera_id)
        proj = cam.img_from_cam(xc) if xc[2] > 0 else None
        seen = np.asarray(image.points2D[el.point2D_idx].xy)
        err = float(np.linalg.norm(np.asarray(proj).ravel()[:2] - seen)) if proj is not None else math.inf
        obs.append((el.image_id, el.point2D_idx, float(xc[2]), err))
        centers.append(pose.inverse().translation)
    r1, r2 = point.xyz - centers[0], point.xyz - centers[1]
    cos = float(np.dot(r1, r2) / max(np.linalg.norm(r1) * np.linalg.norm(r2), 1e-12))
    return obs, math.degrees(math.acos(max(-1.0, min(1.0, cos))))


def filter_points(rec, p):
    for pid in list(rec.point3D_ids()):
        obs, angle = point_geometry(rec, rec.point3D(pid))
        if angle < MIN_TRI_ANGLE_DEG or any(z <= 0 or e > MAX_REPROJ_PX for _, _, z, e in obs):
            rec.delete_point3D(pid)


def sampson_px(rec, xa, xb):
    """Sampson distance of one correspondence to the essential matrix of the refined poses, in pixels."""
    import numpy as np

    cam = rec.camera(1)
    rel = cam_from_world(rec.image(2)) * cam_from_world(rec.image(1)).inverse()
    t = np.asarray(rel.translation)
    tx = np.array([[0, -t[2], t[1]], [t[2], 0, -t[0]], [-t[1], t[0], 0]])
    E = tx @ rel.rotation.matrix()
    a = np.append(cam.cam_from_img(np.asarray(xa).reshape(1, 2))[0], 1.0)
    b = np.append(cam.cam_from_img(np.asarray(xb).reshape(1, 2))[0], 1.0)
    Ea, Etb = E @ a, E.T @ b
    d = float(b @ Ea) ** 2 / max(Ea[0] ** 2 + Ea[1] ** 2 + Etb[0] ** 2 + Etb[1] ** 2, 1e-18)
    return math.sqrt(d) * cam.mean_focal_length()


def record_of(rec, p, num_matches, size):
    points, errors = [], []
    for pid in sorted(rec.point3D_ids()):
        point = rec.point3D(pid)
        obs, angle = point_geometry(rec, point)
        by_image = {i: (k, z, e) for i, k, z, e in obs}
        (ka, za, ea), (kb, zb, eb) = by_image[1], by_image[2]
        xa = rec.image(1).points2D[ka].xy
        xb = rec.image(2).points2D[kb].xy
        point = {"x1": float(xa[0]) - 0.5, "y1": float(xa[1]) - 0.5, "x2": float(xb[0]) - 0.5,
                 "y2": float(xb[1]) - 0.5, "depth1": za, "depth2": zb,
                 "sampson_px": sampson_px(rec, xa, xb), "tri_angle_deg": angle}
        # A degenerate refined pose can leave a cue undefined; JSON has no NaN.
        if all(math.isfinite(v) for v in point.values()):
            errors += [ea, eb]
            points.append(point)
    if len(points) < 8:
        return "too_few_points"
    zero = {"fundamental_ms": 0.0, "focal_search_ms": 0.0, "triangulation_ms": 0.0, "total_ms": 0.0}
    return {"width": size[0], "height": size[1], "focal_px": float(rec.camera(1).mean_focal_length()),
            "focal_observable": True, "mean_reproj_error_px": sum(errors) / len(errors),
            "num_matches": num_matches, "points": points,
            "timings_ms": {"features": 0.0, "matching": 0.0, "two_view": zero}}


def reconstruct_planned_pairs(dataset, out_jsonl):
    """Every pair planned in `dataset`'s manifests (a depthmine run of image-folder inputs) →
    records in `out_jsonl`. Returns {reason: count} with "reconstructed" among them."""
    colmap = Colmap()
    counts = {}
    lines = []
    for mpath in sorted((Path(dataset) / "manifests").glob("*.json")):
        m = json.loads(mpath.read_text())
        st = m["stats"]
        if not st.get("pairs"):
            continue
        size = (st["width"], st["height"])
        pairs = [(q["first"], q["second"]) for q in st["pairs"]]
        frames = read_frames(m["input"], sorted({f for q in pairs for f in q}), size)
        feats = {k: colmap.features(g) for k, g in frames.items()}
        for a, b in pairs:
            if a not in feats or b not in feats:
                counts["frame_unavailable"] = counts.get("frame_unavailable", 0) + 1
                continue
            r = colmap.reconstruct(feats[a], feats[b], size)
            if isinstance(r, str):
                counts[r] = counts.get(r, 0) + 1
                continue
            counts["reconstructed"] = counts.get("reconstructed", 0) + 1
            lines.append(json.dumps({"sequence": m["input"], "frames": [a, b], **r}, allow_nan=False))
    Path(out_jsonl).write_text("\n".join(lines) + ("\n" if lines else ""))
    return counts
