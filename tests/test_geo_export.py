"""Latitude/longitude outputs against independent geodesy, and every export format parsed back."""

from __future__ import annotations

import json
import math
import xml.etree.ElementTree as ET

import numpy as np
import pandas as pd
import pytest
from conftest import reference_drop, run_cli, write_yaml

from airdrop.output import geo

A, F = 6378137.0, 1 / 298.257223563
E2 = F * (2 - F)
LAT0, LON0, N_GEOID = 46.5, 7.25, 49.5


def radii(lat_deg):
    """Meridian (M) and prime-vertical (N) radii of curvature of WGS-84 (m), closed form."""
    s2 = math.sin(math.radians(lat_deg)) ** 2
    return A * (1 - E2) / (1 - E2 * s2) ** 1.5, A / math.sqrt(1 - E2 * s2)


def tangent_plane_truth(north, east, lat0, lon0, h0):
    """Independent closed form: the point north/east of the origin on its tangent plane, in ECEF
    (Hofmann-Wellenhof et al. 2008, sec. 10.2), back to geodetic by fixed-point iteration on latitude."""
    la, lo = math.radians(lat0), math.radians(lon0)
    _, n0 = radii(lat0)
    o = np.array([(n0 + h0) * math.cos(la) * math.cos(lo), (n0 + h0) * math.cos(la) * math.sin(lo),
                  (n0 * (1 - E2) + h0) * math.sin(la)])
    e_hat = np.array([-math.sin(lo), math.cos(lo), 0.0])
    n_hat = np.array([-math.sin(la) * math.cos(lo), -math.sin(la) * math.sin(lo), math.cos(la)])
    p = o[:, None] + np.outer(n_hat, north) + np.outer(e_hat, east)
    x, y, z = p
    rho = np.hypot(x, y)
    lat = np.arctan2(z, rho * (1 - E2))
    for _ in range(10):
        nn = A / np.sqrt(1 - E2 * np.sin(lat) ** 2)
        h = rho / np.cos(lat) - nn
        lat = np.arctan2(z, rho * (1 - E2 * nn / (nn + h)))
    return np.degrees(lat), np.degrees(np.arctan2(y, x))


def test_ecef_of_known_points():
    # the equator/prime meridian point is (a, 0, 0); the pole is (0, 0, b), b = a (1 - f)
    x, y, z = geo.geodetic_to_ecef([0.0, 90.0], [0.0, 0.0], [0.0, 0.0])
    assert (x[0], y[0], z[0]) == pytest.approx((A, 0.0, 0.0), abs=1e-6)
    assert (x[1], z[1]) == pytest.approx((0.0, A * (1 - F)), abs=1e-6)


@pytest.mark.parametrize("d_m, tol_deg", [(100.0, 1e-10), (5000.0, 2e-7)])
def test_small_offsets_match_radii_of_curvature(d_m, tol_deg):
    # north offset d: dlat = d / M(lat_mid); east offset d: dlon = d / (N cos lat)
    lat, lon = geo.ltp_to_geodetic(np.array([d_m, 0.0]), np.array([0.0, d_m]), LAT0, LON0, 0.0)
    m_mid, _ = radii(LAT0 + math.degrees(d_m / radii(LAT0)[0]) / 2)
    assert lat[0] - LAT0 == pytest.approx(math.degrees(d_m / m_mid), abs=tol_deg)
    assert lon[0] == pytest.approx(LON0, abs=1e-12)
    _, n0 = radii(LAT0)
    assert lon[1] - LON0 == pytest.approx(math.degrees(d_m / (n0 * math.cos(math.radians(LAT0)))), abs=tol_deg)


def test_roundtrip_and_heights():
    ref = geo.GeoReference(LAT0, LON0, 420.0, N_GEOID)
    n = np.linspace(-3000, 3000, 7)
    e = np.linspace(2000, -2000, 7)
    lat, lon, h = ref.to_geodetic(n, e, np.full(7, 1000.0))
    assert np.allclose(h, 1000.0 + N_GEOID)
    back_n, back_e, _ = geo.local_tangent_plane(lat, lon, 420.0 + N_GEOID, LAT0, LON0, 420.0 + N_GEOID)
    assert np.allclose(back_n, n, rtol=0, atol=2e-3) and np.allclose(back_e, e, rtol=0, atol=2e-3)  # tangent plane vs surface
    # scalars in, floats out (the landing point of summaries)
    la, lo = geo.ltp_to_geodetic(10.0, 0.0, LAT0, LON0)
    assert isinstance(la, float) and la > LAT0


def _signed_area(x, y):
    return 0.5 * float(np.sum(x[:-1] * y[1:] - x[1:] * y[:-1]))


def test_ellipse_ring_geometry():
    n, e = geo.ellipse_ring(100.0, -50.0, 300.0, 100.0, 30.0, n=90)
    assert (n[0], e[0]) == (n[-1], e[-1])
    assert _signed_area(e, n) > 0  # counter-clockwise seen from above
    # every vertex on the ellipse: major axis 30 deg clockwise from north
    th = math.radians(30.0)
    dn, de = n - 100.0, e + 50.0
    along = dn * math.cos(th) + de * math.sin(th)
    across = -dn * math.sin(th) + de * math.cos(th)
    assert np.allclose((along / 300.0) ** 2 + (across / 100.0) ** 2, 1.0)
    assert _signed_area(e, n) == pytest.approx(math.pi * 300 * 100, rel=3e-3)


# ----------------------------------------------------------------------------- simulate results
def _scenario(**extra):
    return reference_drop(**{"release.altitude_m": 600, "release.latitude_deg": LAT0, "release.longitude_deg": LON0,
                             "release.geoid_height_m": N_GEOID, "environment.ground_altitude_m": 100,
                             "environment.wind": {"model": "constant", "speed_mps": 4.0, "from_deg": 250.0}, **extra})


@pytest.fixture(scope="module")
def sim_dir(tmp_path_factory):
    import airdrop

    out = tmp_path_factory.mktemp("sim") / "one"
    airdrop.simulate(_scenario(), out=out)
    return out


def test_trajectory_has_lat_lon_columns(sim_dir):
    df = pd.read_parquet(sim_dir / "trajectory.parquet")
    s = json.loads((sim_dir / "summary.json").read_text())
    m, n = radii(LAT0)
    assert df["east_m"].abs().max() > 100.0  # the wind carried it away from the release point
    # first order (d / radius of curvature): within the neglected (d / R)^2 tan(lat) terms, 1e-7 deg here
    assert np.allclose(df["latitude_deg"], LAT0 + np.degrees(df["north_m"] / m), rtol=0, atol=1e-7)
    assert np.allclose(df["longitude_deg"], LON0 + np.degrees(df["east_m"] / (n * math.cos(math.radians(LAT0)))),
                       rtol=0, atol=1e-7)
    # exact tangent-plane mapping, by an independent closed form: 1e-10 deg = 10 micrometres
    lat, lon = tangent_plane_truth(df["north_m"].to_numpy(), df["east_m"].to_numpy(), LAT0, LON0, 100 + N_GEOID)
    assert np.allclose(df["latitude_deg"], lat, rtol=0, atol=1e-10)
    assert np.allclose(df["longitude_deg"], lon, rtol=0, atol=1e-10)
    assert np.allclose(df["height_ellipsoid_m"], df["altitude_m"] + N_GEOID, rtol=0, atol=1e-9)
    assert s["geodesy"]["geoid_height_m"] == N_GEOID
    land = s["landing"]
    lat, lon = tangent_plane_truth(np.array([land["north_m"]]), np.array([land["east_m"]]), LAT0, LON0, 100 + N_GEOID)
    assert (land["latitude_deg"], land["longitude_deg"]) == pytest.approx((lat[0], lon[0]), abs=1e-10)
    assert land["height_ellipsoid_m"] == pytest.approx(100 + N_GEOID)


def test_without_position_no_columns_and_export_says_why(tmp_path):
    import airdrop

    out = tmp_path / "nopos"
    airdrop.simulate(reference_drop(**{"release.altitude_m": 300}), out=out)
    assert "latitude_deg" not in pd.read_parquet(out / "trajectory.parquet").columns
    r = run_cli("export", "geojson", out, "--out", tmp_path / "x.geojson")
    assert r.returncode == 2 and "release.latitude_deg" in r.stderr and "Traceback" not in r.stderr


def test_export_simulate_geojson_kml_csv(sim_dir, tmp_path):
    df = pd.read_parquet(sim_dir / "trajectory.parquet")
    for fmt in ("geojson", "kml", "csv"):
        r = run_cli("export", fmt, sim_dir, "--out", tmp_path / f"t.{fmt}")
        assert r.returncode == 0, r.stderr
    # GeoJSON: RFC 7946 [lon, lat, h]
    gj = json.loads((tmp_path / "t.geojson").read_text())
    assert gj["type"] == "FeatureCollection"
    line = next(f for f in gj["features"] if f["properties"]["name"] == "trajectory")
    c = np.array(line["geometry"]["coordinates"])
    assert line["geometry"]["type"] == "LineString" and c.shape == (len(df), 3)
    assert np.allclose(c[:, 0], df["longitude_deg"], rtol=0, atol=1e-9) and np.allclose(c[:, 1], df["latitude_deg"], rtol=0, atol=1e-9)
    assert np.allclose(c[:, 2], df["height_ellipsoid_m"], rtol=0, atol=1e-3)
    land = next(f for f in gj["features"] if f["properties"]["name"] == "landing")["geometry"]["coordinates"]
    assert land[:2] == pytest.approx([df["longitude_deg"].iloc[-1], df["latitude_deg"].iloc[-1]], abs=1e-7)
    # KML: lon,lat,alt with the altitude above sea level (altitudeMode absolute)
    ns = {"k": "http://www.opengis.net/kml/2.2"}
    root = ET.parse(tmp_path / "t.kml").getroot()
    ls = root.find(".//k:LineString", ns)
    assert ls.find("k:altitudeMode", ns).text == "absolute"
    kc = np.array([[float(v) for v in t.split(",")] for t in ls.find("k:coordinates", ns).text.split()])
    assert np.allclose(kc[:, 0], df["longitude_deg"], rtol=0, atol=1e-9) and np.allclose(kc[:, 1], df["latitude_deg"], rtol=0, atol=1e-9)
    assert np.allclose(kc[:, 2], df["altitude_m"], rtol=0, atol=1e-3)
    # CSV: one row per vertex
    csv = pd.read_csv(tmp_path / "t.csv")
    tr = csv[csv.feature == "trajectory"]
    assert np.allclose(tr["latitude_deg"], df["latitude_deg"], rtol=0, atol=1e-9)
    assert np.allclose(tr["time_s"], df["time_s"])
    # never overwrite silently
    r = run_cli("export", "csv", sim_dir, "--out", tmp_path / "t.csv")
    assert r.returncode == 2 and "--overwrite" in r.stderr


# ----------------------------------------------------------------------------- montecarlo results
@pytest.fixture(scope="module")
def mc_dir(tmp_path_factory):
    import airdrop

    s = _scenario(dispersions={"environment.wind.speed_mps": {"uniform": [1.0, 7.0]},
                               "environment.wind.from_deg": {"uniform": [200, 300]},
                               "parachutes.main.cd": {"normal": {"sigma_pct": 5}}})
    out = tmp_path_factory.mktemp("mc") / "mc"
    airdrop.montecarlo(s, n=24, seed=3, out=out, plots=True)
    return out


def test_samples_have_landing_lat_lon(mc_dir):
    df = pd.read_parquet(mc_dir / "samples.parquet")
    lat, lon = tangent_plane_truth(df["landing_north_m"].to_numpy(), df["landing_east_m"].to_numpy(), LAT0, LON0,
                                   100 + N_GEOID)
    assert np.allclose(df["landing_latitude_deg"], lat, rtol=0, atol=1e-10)
    assert np.allclose(df["landing_longitude_deg"], lon, rtol=0, atol=1e-10)
    assert np.allclose(df["landing_height_ellipsoid_m"], 100 + N_GEOID, rtol=0, atol=1e-9)
    assert (mc_dir / "landing_map.png").stat().st_size > 10_000


def test_export_montecarlo_points_ellipses_cep(mc_dir, tmp_path):
    df = pd.read_parquet(mc_dir / "samples.parquet")
    s = json.loads((mc_dir / "summary.json").read_text())
    ref = geo.GeoReference.from_dict(s["geodesy"])
    for fmt in ("geojson", "kml", "csv"):
        r = run_cli("export", fmt, mc_dir, "--out", tmp_path / f"m.{fmt}")
        assert r.returncode == 0, r.stderr
    gj = json.loads((tmp_path / "m.geojson").read_text())
    pts = {f["properties"]["sample"]: f["geometry"]["coordinates"] for f in gj["features"]
           if f["properties"]["name"] == "landing"}
    assert sorted(pts) == df["sample"].tolist()
    for row in df.itertuples():
        assert pts[row.sample][:2] == pytest.approx([row.landing_longitude_deg, row.landing_latitude_deg], abs=1e-9)
    h0 = ref.ground_altitude_m + ref.n_m
    cep = next(f for f in gj["features"] if f["properties"]["name"] == "CEP")
    ring = np.array(cep["geometry"]["coordinates"][0])
    assert (ring[0] == ring[-1]).all() and _signed_area(ring[:, 0], ring[:, 1]) > 0  # closed, counter-clockwise
    rn, re_, _ = geo.local_tangent_plane(ring[:, 1], ring[:, 0], h0, ref.latitude_deg, ref.longitude_deg, h0)
    nom = s["nominal_landing"]
    assert np.allclose(np.hypot(rn - nom["north_m"], re_ - nom["east_m"]), s["cep_m"], rtol=1e-6)
    # the CEP is the median miss distance: half the landing points inside
    assert np.mean(df["miss_distance_m"] <= s["cep_m"]) == pytest.approx(0.5, abs=1 / len(df))
    # 2-sigma ellipse: every vertex at Mahalanobis distance 2 of the landing points' mean and covariance
    el = next(f for f in gj["features"] if f["properties"]["name"] == "ellipse 2 sigma")
    ring = np.array(el["geometry"]["coordinates"][0])
    rn, re_, _ = geo.local_tangent_plane(ring[:, 1], ring[:, 0], h0, ref.latitude_deg, ref.longitude_deg, h0)
    xy = np.column_stack([df["landing_north_m"], df["landing_east_m"]])
    d = np.column_stack([rn, re_]) - xy.mean(axis=0)
    md = np.sqrt(np.einsum("ij,jk,ik->i", d, np.linalg.inv(np.cov(xy.T)), d))
    assert np.allclose(md, 2.0, rtol=1e-4)
    # KML: the same landing points, polygons with closed rings
    ns = {"k": "http://www.opengis.net/kml/2.2"}
    root = ET.parse(tmp_path / "m.kml").getroot()
    got = {}
    for pm in root.iter(f"{{{ns['k']}}}Placemark"):
        name = pm.find("k:name", ns).text
        if name.startswith("sample "):
            lon, lat, _ = (float(v) for v in pm.find(".//k:coordinates", ns).text.split(","))
            got[int(name.split()[1])] = (lat, lon)
    assert sorted(got) == df["sample"].tolist()
    for row in df.itertuples():
        assert got[row.sample] == pytest.approx((row.landing_latitude_deg, row.landing_longitude_deg), abs=1e-9)
    assert len(root.findall(".//k:Polygon", ns)) == 1 + sum(e["semi_major_m"] is not None for e in s["ellipses"])
    # CSV: landing rows match the columns
    csv = pd.read_csv(tmp_path / "m.csv")
    lr = csv[csv.feature == "landing"].sort_values("sample")
    assert np.allclose(lr["latitude_deg"], df["landing_latitude_deg"], rtol=0, atol=1e-9)
    assert np.allclose(lr["longitude_deg"], df["landing_longitude_deg"], rtol=0, atol=1e-9)


def test_export_bad_input(tmp_path):
    r = run_cli("export", "shapefile", tmp_path, "--out", tmp_path / "x")
    assert r.returncode == 2 and "geojson" in r.stderr
    r = run_cli("export", "kml", tmp_path / "missing", "--out", tmp_path / "x.kml")
    assert r.returncode == 2 and "not a folder" in r.stderr


def test_yaml_scenario_file_runs(tmp_path):
    # the position keys are part of the file format (schema), not only of dict input
    path = write_yaml(tmp_path / "s.yaml", _scenario())
    r = run_cli("validate", path)
    assert r.returncode == 0, r.stderr
