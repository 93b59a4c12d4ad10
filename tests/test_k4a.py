"""The Azure Kinect depth camera exactly as the Sensor SDK computes it: the SDK's own
test calibration (tests/data/k4a, a Rational 6KT lens with a centre of distortion),
projected and unprojected by plastr and by an oracle written here from the SDK's
published formula (`transformation_project_internal`, mode-specific calibration), in
every depth mode and both lens models."""

import json
import math
from pathlib import Path

import numpy as np
import pytest

import plastr
from plastr import sensing as S
from plastr._core import depth_to_points, render_depth

FIXTURE = Path(__file__).parent / "data" / "k4a" / "TestCalibration.json"
DEPTH_MODES = ["NFOV_2X2BINNED", "NFOV_UNBINNED", "WFOV_2X2BINNED", "WFOV_UNBINNED"]
LENSES = {
    "rational_6kt": "CALIBRATION_LensDistortionModelRational6KT",
    "brown_conrady": "CALIBRATION_LensDistortionModelBrownConrady",
}
# transformation_get_mode_specific_depth_camera_calibration: binned calibration size,
# crop offset, output size
SDK_MODES = {
    "NFOV_2X2BINNED": ((512, 512), (96, 90), (320, 288)),
    "NFOV_UNBINNED": ((1024, 1024), (192, 180), (640, 576)),
    "WFOV_2X2BINNED": ((512, 512), (0, 0), (512, 512)),
    "WFOV_UNBINNED": ((1024, 1024), (0, 0), (1024, 1024)),
}


def calibration(tmp_path, lens):
    """The fixture with its depth camera's ModelType set to ``lens``."""
    data = json.loads(FIXTURE.read_text())
    depth = data["CalibrationInformation"]["Cameras"][0]
    depth["Intrinsics"]["ModelType"] = LENSES[lens]
    path = tmp_path / f"{lens}.json"
    path.write_text(json.dumps(data))
    return path, depth


class Oracle:
    """The SDK's projection for one depth mode, in float64."""

    def __init__(self, depth, lens, mode):
        p = depth["Intrinsics"]["ModelParameters"]
        (bw, bh), (ox, oy), (self.width, self.height) = SDK_MODES[mode]
        self.cx, self.cy = p[0] * bw - ox - 0.5, p[1] * bh - oy - 0.5
        self.fx, self.fy = p[2] * bw, p[3] * bh
        self.k = p[4:10]
        self.codx, self.cody, self.p2, self.p1 = p[10:14]
        self.radius = depth["MetricRadius"]
        self.rational = lens == "rational_6kt"

    def project(self, xyz):
        xyz = np.asarray(xyz, float)
        return self.distorted_pixel(xyz[:, 0] / xyz[:, 2], xyz[:, 1] / xyz[:, 2])

    def distorted_pixel(self, x, y):
        k1, k2, k3, k4, k5, k6 = self.k
        xp, yp = x - self.codx, y - self.cody
        rs = xp * xp + yp * yp
        a = 1 + k1 * rs + k2 * rs**2 + k3 * rs**3
        b = 1 + k4 * rs + k5 * rs**2 + k6 * rs**3
        d = a / b
        cross = 1.0 if self.rational else 2.0
        xd = xp * d + (rs + 2 * xp * xp) * self.p2 + cross * xp * yp * self.p1
        yd = yp * d + (rs + 2 * yp * yp) * self.p1 + cross * xp * yp * self.p2
        uv = np.stack([(xd + self.codx) * self.fx + self.cx, (yd + self.cody) * self.fy + self.cy], axis=1)
        uv[rs > self.radius**2] = np.nan
        return uv

    def unproject(self, uv, z):
        """Newton on the projection (numerical Jacobian) from the pinhole guess."""
        uv = np.asarray(uv, float)
        x, y = (uv[:, 0] - self.cx) / self.fx, (uv[:, 1] - self.cy) / self.fy
        h = 1e-7
        for _ in range(50):
            f = self.distorted_pixel(x, y)
            e = f - uv
            jx = (self.distorted_pixel(x + h, y) - f) / h
            jy = (self.distorted_pixel(x, y + h) - f) / h
            det = jx[:, 0] * jy[:, 1] - jy[:, 0] * jx[:, 1]
            x = x - (jy[:, 1] * e[:, 0] - jy[:, 0] * e[:, 1]) / det
            y = y - (-jx[:, 1] * e[:, 0] + jx[:, 0] * e[:, 1]) / det
        return np.stack([x * z, y * z, np.broadcast_to(z, x.shape)], axis=1)


def pixels(oracle, step):
    """Pixel centres on a grid over the whole image."""
    us, vs = np.meshgrid(np.arange(0, oracle.width, step), np.arange(0, oracle.height, step))
    return np.stack([us.ravel(), vs.ravel()], axis=1).astype(float)


@pytest.mark.parametrize("lens", sorted(LENSES))
@pytest.mark.parametrize("mode", DEPTH_MODES)
def test_projection_and_unprojection_agree_with_the_sdk(tmp_path, lens, mode):
    path, depth = calibration(tmp_path, lens)
    cam = S.CameraModel.from_k4a_json(path, mode)
    sdk = Oracle(depth, lens, mode)
    assert (cam.width, cam.height) == (sdk.width, sdk.height)
    assert (cam.fx, cam.fy, cam.cx, cam.cy) == pytest.approx((sdk.fx, sdk.fy, sdk.cx, sdk.cy), abs=1e-9)
    assert (cam.lens, cam.codx, cam.cody) == (lens, sdk.codx, sdk.cody) and cam.codx != 0
    assert cam.metric_radius == sdk.radius
    # points over the field of view (half-angle up to 55° off the axis), 0.5 to 3 m away
    rng = np.random.default_rng(7)
    n = 2000
    ang, az = np.radians(rng.uniform(0, 55, n)), rng.uniform(0, 2 * math.pi, n)
    z = rng.uniform(0.5, 3.0, n)
    xyz = np.stack([np.tan(ang) * np.cos(az) * z, np.tan(ang) * np.sin(az) * z, z], axis=1)
    ours, theirs = cam.project(xyz), sdk.project(xyz)
    np.testing.assert_array_equal(np.isnan(ours), np.isnan(theirs))
    assert np.nanmax(np.abs(ours - theirs)) < 1e-3
    # unprojection: every pixel's ray, at 0.9 m, against the oracle's Newton
    uv = pixels(sdk, 7)
    pts = cam.unproject(uv, np.full(len(uv), 0.9))
    ok = np.isfinite(pts[:, 0])
    assert ok.mean() > 0.7, ok.mean()
    expected = sdk.unproject(uv[ok], 0.9)
    assert np.max(np.abs(pts[ok] - expected)) < 1e-6
    # and the oracle projects them back onto their pixels
    assert np.max(np.abs(sdk.project(pts[ok]) - uv[ok])) < 1e-3


@pytest.mark.parametrize("lens", sorted(LENSES))
def test_round_trips_and_the_metric_radius(tmp_path, lens):
    path, _ = calibration(tmp_path, lens)
    cam = S.CameraModel.from_k4a_json(path, "WFOV_UNBINNED")
    sdk = Oracle(json.loads(path.read_text())["CalibrationInformation"]["Cameras"][0], lens, "WFOV_UNBINNED")
    uv = pixels(sdk, 13)
    z = np.linspace(0.4, 2.5, len(uv))
    pts = cam.unproject(uv, z)
    ok = np.isfinite(pts[:, 0])
    assert 0.5 < ok.mean() < 1.0, ok.mean()  # WFOV's corners lie beyond the metric radius
    np.testing.assert_allclose(cam.project(pts[ok]), uv[ok], atol=1e-6)
    np.testing.assert_allclose(cam.unproject(cam.project(pts[ok]), z[ok]), pts[ok], atol=1e-9)
    # the pixels without a ray are those whose ray the SDK finds beyond the radius
    np.testing.assert_array_equal(np.isfinite(sdk.unproject(uv, 1.0)[:, 0]), ok)
    r = cam.metric_radius
    beyond = [[cam.codx + 1.01 * r, cam.cody, 1.0], [2 * cam.codx, 2 * (cam.cody - 1.01 * r), 2.0]]
    assert np.isnan(cam.project(beyond)).all()
    assert np.isfinite(cam.project([[cam.codx + 0.99 * r, cam.cody, 1.0]])).all()


def test_depth_to_points_and_rendering_use_the_centre_of_distortion(tmp_path):
    path, depth = calibration(tmp_path, "rational_6kt")
    cam = S.CameraModel.from_k4a_json(path, "NFOV_2X2BINNED")
    sdk = Oracle(depth, "rational_6kt", "NFOV_2X2BINNED")
    image = np.full((cam.height, cam.width), 0.9)
    pts = depth_to_points(image, cam, np.eye(4))
    expected = sdk.unproject(pixels(sdk, 1), 0.9)
    assert pts.shape == expected.shape  # NFOV lies well inside the metric radius
    assert np.max(np.abs(pts - expected)) < 1e-6
    # a flat surface rendered through this camera and ingested back is flat
    em = plastr.ElevationMap(np.full((300, 400), 0.004), 0.003, (0.0, 0.0))
    pose = S.looking_at((0.6, 0.45), 0.8)
    d = render_depth(cam, pose, em)
    assert np.isfinite(d).mean() > 0.8
    back, mask = S.depth_to_elevation(d, cam, pose, em.resolution, em.origin, em.shape)
    assert mask.mean() > 0.6 and np.max(np.abs(back.data[mask] - 0.004)) < 1e-6
    # dropping codx, as plastr did before, is 50 times the tolerance above
    flat = S.CameraModel(cam.fx, cam.fy, cam.cx, cam.cy, cam.width, cam.height, cam.distortion, lens="rational_6kt")
    shift = np.hypot(*(flat.project(expected) - cam.project(expected)).T)
    assert shift.max() > 0.05, shift.max()


@pytest.mark.parametrize(
    "model", ["CALIBRATION_LensDistortionModelTheta", "CALIBRATION_LensDistortionModelPolynomial3K"]
)
def test_lens_models_the_sdk_does_not_project_are_refused_by_name(tmp_path, model):
    data = json.loads(FIXTURE.read_text())
    data["CalibrationInformation"]["Cameras"][0]["Intrinsics"]["ModelType"] = model
    (tmp_path / "c.json").write_text(json.dumps(data))
    with pytest.raises(S.SensingError, match=model):
        S.CameraModel.from_k4a_json(tmp_path / "c.json")


@pytest.mark.parametrize("radius, match", [(0, "MetricRadius must be > 0"), ("wide", "must be a number")])
def test_a_bad_metric_radius_is_refused(tmp_path, radius, match):
    data = json.loads(FIXTURE.read_text())
    data["CalibrationInformation"]["Cameras"][0]["MetricRadius"] = radius
    (tmp_path / "c.json").write_text(json.dumps(data))
    with pytest.raises(S.SensingError, match=match):
        S.CameraModel.from_k4a_json(tmp_path / "c.json")


@pytest.mark.parametrize(
    "kwargs, error, match",
    [
        ({"lens": "fisheye"}, S.SensingError, 'unknown lens model "fisheye"'),
        ({"lens": 3}, TypeError, "lens"),
        ({"codx": float("nan")}, ValueError, "codx"),
        ({"cody": "x"}, TypeError, "cody"),
        ({"metric_radius": -1.0}, S.SensingError, "metric_radius must be > 0"),
    ],
)
def test_bad_lens_keywords_name_the_value(kwargs, error, match):
    with pytest.raises(error, match=match):
        S.CameraModel(500.0, 500.0, 320.0, 240.0, 640, 480, [], **kwargs)
