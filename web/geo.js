// WGS84 degrees <-> local metres (x east, y north) around an origin, equirectangular with the
// ellipsoid's local radii of curvature at the origin's latitude. It departs from the service's
// azimuthal equidistant frame (gcs.geo) by 0.03 m at 500 m from the origin, 0.1 m at 1 km and
// 0.4 m at 2 km (checked against pyproj at 50.8 N): plenty for drawing a plant.

const A = 6378137.0; // WGS84 semi-major axis, m
const E2 = 6.69437999014e-3; // WGS84 first eccentricity squared
const RAD = Math.PI / 180;

/** A local frame: `toLocal(lon, lat) -> [x, y]` metres, `toLonLat(x, y) -> [lon, lat]`. */
export class LocalFrame {
  constructor(origin) {
    this.origin = { lat: Number(origin.lat), lon: Number(origin.lon), alt: origin.alt || 0 };
    const phi = this.origin.lat * RAD;
    const w = 1 - E2 * Math.sin(phi) ** 2;
    const meridional = (A * (1 - E2)) / w ** 1.5; // radius of curvature N-S, m
    const normal = A / Math.sqrt(w); // radius of curvature E-W, m
    this.mPerDegLat = meridional * RAD;
    this.mPerDegLon = normal * Math.cos(phi) * RAD;
  }

  toLocal(lon, lat) {
    return [(lon - this.origin.lon) * this.mPerDegLon, (lat - this.origin.lat) * this.mPerDegLat];
  }

  toLonLat(x, y) {
    return [this.origin.lon + x / this.mPerDegLon, this.origin.lat + y / this.mPerDegLat];
  }

  same(origin) {
    return origin && origin.lat === this.origin.lat && origin.lon === this.origin.lon;
  }
}

/** A "nice" length (1, 2 or 5 times a power of ten) close to and at most `x`. */
export function niceLength(x) {
  if (!(x > 0)) return 1;
  const p = 10 ** Math.floor(Math.log10(x));
  for (const m of [5, 2, 1]) if (m * p <= x) return m * p;
  return p;
}

/** "950 m", "1.2 km". */
export function formatMetres(m) {
  if (Math.abs(m) >= 1000) return `${(m / 1000).toFixed(m % 1000 === 0 ? 0 : 1)} km`;
  if (Math.abs(m) >= 10) return `${Math.round(m)} m`;
  return `${Number(m.toPrecision(2))} m`;
}
