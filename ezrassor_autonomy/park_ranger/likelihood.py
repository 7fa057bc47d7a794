"""Likelihood of a local DEM for every particle at once (pure numpy + OpenCV, no rospy).

For a heading theta the DEM is rotated ONCE with cv2.warpAffine into a canvas whose rows run along the heading
(forward) and whose columns run to the rover's left, i.e. the axes of the local grid (local_dem.py). In that
canvas the patch a particle would see is the window whose anchor cell (0, c0) sits on the particle, so:

* "zncc" / "residual": masked correlations of the canvas with the masked local DEM (cv2.filter2D, float64,
  which switches to a DFT for big kernels) give, for every canvas cell, the overlap count, the sums and the
  cross term; from them the zero-mean normalised correlation and the least-squares height residual with the
  unknown height offset removed. The per-cell log-likelihood map is then sampled bilinearly at every particle.
* "hist": the seed's measure. Patches for all particles are gathered with fancy indexing (in chunks), each
  patch and the local DEM get a 10-bin histogram over their own min..max, and the OpenCV compareHist formulas
  (CORREL, CHISQR, INTERSECT, BHATTACHARYYA) are evaluated vectorised; tests check them against cv2.compareHist.
"""
import math

import cv2
import numpy as np

HIST_METHODS = {"correl": cv2.HISTCMP_CORREL, "chisqr": cv2.HISTCMP_CHISQR,
                "intersect": cv2.HISTCMP_INTERSECT, "bhattacharyya": cv2.HISTCMP_BHATTACHARYYA}
LIKELIHOODS = ("zncc", "residual", "hist")
_EPS = np.finfo(float).eps


def batch_histograms(values, valid=None, bins=10):
    """Histogram of every row of `values` (P, K) over its own min..max like numpy.histogram's default range
    (a constant row goes to the middle bin of [v-0.5, v+0.5]). Entries where `valid` is False are ignored;
    valid=None (every entry valid) is the fast path."""
    values = np.asarray(values)
    P = values.shape[0]
    if valid is None:
        lo = values.min(axis=1)
        hi = values.max(axis=1)
        v = values
    else:
        lo = np.where(valid, values, np.inf).min(axis=1)
        hi = np.where(valid, values, -np.inf).max(axis=1)
        v = np.where(valid, values, lo[:, None])
    const = ~(hi > lo)
    lo = np.where(const, lo - 0.5, lo)
    span = np.where(const, 1.0, hi - lo)
    b = ((v - lo[:, None]) * (bins / span)[:, None]).astype(np.int32)
    np.clip(b, 0, bins - 1, out=b)
    b += (np.arange(P, dtype=np.int32) * bins)[:, None]
    flat = b.ravel() if valid is None else b[valid]
    return np.bincount(flat, minlength=P * bins).reshape(P, bins).astype(float)


def batch_compare_hist(h1, h2, method):
    """cv2.compareHist(h1, h2_row, method) for every row of h2 (P, B); h1 is (B,). Vectorised OpenCV formulas."""
    h1 = np.asarray(h1, dtype=float)[None, :]
    h2 = np.asarray(h2, dtype=float)
    if method == cv2.HISTCMP_CORREL:
        n = h1.shape[1]
        s1, s2 = h1.sum(1), h2.sum(1)
        num = (h1 * h2).sum(1) - s1 * s2 / n
        den2 = ((h1 * h1).sum(1) - s1 * s1 / n) * ((h2 * h2).sum(1) - s2 * s2 / n)
        with np.errstate(invalid="ignore", divide="ignore"):
            return np.where(np.abs(den2) > _EPS, num / np.sqrt(np.abs(den2)), 1.0)
    if method == cv2.HISTCMP_CHISQR:
        a = h1 - h2
        with np.errstate(invalid="ignore", divide="ignore"):
            return np.where(np.abs(h1) > _EPS, a * a / h1, 0.0).sum(1)
    if method == cv2.HISTCMP_INTERSECT:
        return np.minimum(h1, h2).sum(1)
    if method == cv2.HISTCMP_BHATTACHARYYA:
        s = h1.sum(1) * h2.sum(1)
        scale = np.where(np.abs(s) > _EPS, 1.0 / np.sqrt(np.abs(s) + (np.abs(s) <= _EPS)), 1.0)
        bc = np.sqrt(h1 * h2).sum(1)
        return np.sqrt(np.maximum(1.0 - bc * scale, 0.0))
    raise ValueError(f"unsupported compareHist method {method}")


def hist_similarity(d, method, n_cells):
    """Map a compareHist result to a similarity >= 0 (bigger = better). CORREL keeps the seed's 1 + d."""
    if method == cv2.HISTCMP_CORREL:
        return np.clip(1.0 + d, 0.0, 2.0)
    if method == cv2.HISTCMP_CHISQR:
        return 1.0 / (1.0 + d)
    if method == cv2.HISTCMP_INTERSECT:
        return d / max(n_cells, 1)
    return 1.0 - d


class RotatedDem:
    """The DEM resampled for one heading: canvas[a, b] = DEM at pixel P = q0 + a*u + b*v (DEM pixel units, i
    along x, j along y), u = (cos, sin) the heading and v = (-sin, cos) its left."""

    def __init__(self, heights, valid, heading, pad):
        ny, nx = heights.shape
        self.heading = float(heading)
        c, s = math.cos(heading), math.sin(heading)
        self.u = np.array([c, s])
        self.v = np.array([-s, c])
        corners = np.array([[0, 0], [nx - 1, 0], [0, ny - 1], [nx - 1, ny - 1]], dtype=float)
        ca, cb = corners @ self.u, corners @ self.v
        self.q0 = (ca.min() - pad) * self.u + (cb.min() - pad) * self.v
        rows = int(math.ceil(ca.max() - ca.min())) + 1 + 2 * pad
        cols = int(math.ceil(cb.max() - cb.min())) + 1 + 2 * pad
        m = np.array([[self.v[0], self.u[0], self.q0[0]], [self.v[1], self.u[1], self.q0[1]]])
        flags = cv2.INTER_LINEAR | cv2.WARP_INVERSE_MAP
        self.image = cv2.warpAffine(heights, m, (cols, rows), flags=flags, borderMode=cv2.BORDER_REPLICATE)
        vv = cv2.warpAffine(valid.astype(np.float64), m, (cols, rows), flags=flags,
                            borderMode=cv2.BORDER_CONSTANT, borderValue=0.0)
        self.valid = (vv > 0.999).astype(np.float64)
        self.image = np.where(self.valid > 0, self.image, 0.0)

    def to_canvas(self, pix_ij):
        """DEM pixel coordinates (P, 2) -> canvas (a, b) float coordinates."""
        d = pix_ij - self.q0
        return d @ self.u, d @ self.v


def _bilinear(img, a, b, outside):
    h, w = img.shape
    a0 = np.floor(a).astype(np.int64)
    b0 = np.floor(b).astype(np.int64)
    inside = (a0 >= 0) & (b0 >= 0) & (a0 < h - 1) & (b0 < w - 1)
    a0c = np.clip(a0, 0, h - 2)
    b0c = np.clip(b0, 0, w - 2)
    fa = np.clip(a - a0c, 0.0, 1.0)
    fb = np.clip(b - b0c, 0.0, 1.0)
    v = (img[a0c, b0c] * (1 - fa) * (1 - fb) + img[a0c + 1, b0c] * fa * (1 - fb)
         + img[a0c, b0c + 1] * (1 - fa) * fb + img[a0c + 1, b0c + 1] * fa * fb)
    return np.where(inside, v, outside)


class DemMatcher:
    """Scores a local DEM against the map DEM for many particle positions at once.

    heights: (ny, nx) map DEM (row j along y, column i along x), NaN = no data; cell_m; origin_xy = world (x, y)
    of heights[0, 0]. Rotated canvases are cached per heading (rounded to `heading_quantum_deg`).
    """

    def __init__(self, heights, cell_m, origin_xy, grid, heading_quantum_deg=0.25, cache_size=6):
        h = np.asarray(heights, dtype=np.float64)
        if h.ndim != 2 or min(h.shape) < 2:
            raise ValueError(f"DEM must be a 2-D array of at least 2x2, got shape {h.shape}")
        if not cell_m > 0:
            raise ValueError(f"DEM cell size must be positive, got {cell_m}")
        if abs(grid.cell_m - cell_m) > 1e-9 * cell_m:
            raise ValueError(f"local grid cell {grid.cell_m} m differs from the DEM cell {cell_m} m")
        self.valid = np.isfinite(h)
        if not self.valid.any():
            raise ValueError("DEM has no finite height")
        self.mean = float(h[self.valid].mean())
        self.heights = np.where(self.valid, h - self.mean, 0.0)   # centred for float conditioning
        self.cell_m = float(cell_m)
        self.origin = np.asarray(origin_xy, dtype=float)
        self.grid = grid
        self.pad = grid.n_forward + grid.n_lateral
        self.quantum = math.radians(heading_quantum_deg)
        self._cache = {}
        self._cache_size = cache_size

    def world_to_pix(self, xy):
        return (np.asarray(xy, dtype=float) - self.origin) / self.cell_m

    def rotated(self, heading):
        heading = math.remainder(float(heading), 2 * math.pi)   # issue 8: a huge heading overflowed int()
        key = int(round(heading / self.quantum)) % int(round(2 * math.pi / self.quantum))
        rd = self._cache.get(key)
        if rd is None:
            if len(self._cache) >= self._cache_size:
                self._cache.pop(next(iter(self._cache)))
            rd = RotatedDem(self.heights, self.valid, key * self.quantum, self.pad)
            self._cache[key] = rd
        return rd

    # ----- correlation-based maps -------------------------------------------------------------------------
    def _corr(self, img, kernel):
        return cv2.filter2D(img, cv2.CV_64F, kernel, anchor=(self.grid.c0, 0), borderType=cv2.BORDER_CONSTANT)

    def crop_for(self, rd, a, b):
        """Canvas window (a0, a1, b0, b1) holding every particle's full patch (so maps need not cover the
        whole canvas once the particles have gathered)."""
        H, W = rd.image.shape
        g = self.grid
        fin = np.isfinite(a) & np.isfinite(b)
        if not fin.any():
            return 0, H, 0, W
        a0 = max(int(np.floor(a[fin].min())) - 2, 0)
        a1 = min(int(np.ceil(a[fin].max())) + 3 + g.n_forward, H)
        b0 = max(int(np.floor(b[fin].min())) - 2 - g.c0, 0)
        b1 = min(int(np.ceil(b[fin].max())) + 3 + g.n_lateral - g.c0, W)
        if a1 - a0 < 2 or b1 - b0 < 2:
            return 0, H, 0, W
        return a0, a1, b0, b1

    def moment_maps(self, rd, local, mask, crop=None):
        """Per canvas cell: overlap n, centred covariance, variance of the DEM window and of the local DEM."""
        m = mask.astype(np.float64)
        t = np.where(mask, local, 0.0)
        t = np.where(mask, t - t[mask].mean(), 0.0)
        V, I = rd.valid, rd.image
        if crop is not None:
            a0, a1, b0, b1 = crop
            V, I = V[a0:a1, b0:b1], I[a0:a1, b0:b1]
        VI = V * I
        n = np.maximum(self._corr(V, m), 0.0)
        s_i = self._corr(VI, m)
        s_i2 = self._corr(VI * I, m)
        s_t = self._corr(V, t)
        s_t2 = self._corr(V, t * t)
        s_it = self._corr(VI, t)
        with np.errstate(invalid="ignore", divide="ignore"):
            inv_n = np.where(n > 0.5, 1.0 / np.maximum(n, 1.0), 0.0)
        cov = s_it - s_i * s_t * inv_n
        var_i = np.maximum(s_i2 - s_i * s_i * inv_n, 0.0)
        var_t = np.maximum(s_t2 - s_t * s_t * inv_n, 0.0)
        return n, cov, var_i, var_t

    def loglik_map(self, rd, local, mask, kind, noise_m, zncc_temperature, residual_sigma_m,
                   residual_effective_cells, min_overlap, crop=None):
        """(log-likelihood map, regularised ZNCC map) over the (cropped) canvas. kind "quality" gives the ZNCC
        map only (for the histogram likelihood's match-quality report)."""
        n_tpl = float(mask.sum())
        n, cov, var_i, var_t = self.moment_maps(rd, local, mask, crop)
        # regularised ZNCC: the height-noise variance in both denominators pulls flat windows to 0
        reg = n * noise_m ** 2
        rho = cov / np.sqrt((var_i + reg) * (var_t + reg) + 1e-300)
        enough = n >= min_overlap * n_tpl
        # a window partly off the map: the missing cells count as uncorrelated (ZNCC 0) / as mismatched by the
        # local DEM's own spread (residual), so map edges never look better than a full match
        frac = np.clip(n / max(n_tpl, 1.0), 0.0, 1.0)
        rho = np.where(enough, rho * frac, 0.0)
        if kind == "quality":
            return None, rho
        if kind == "zncc":
            ll = (rho - 1.0) / zncc_temperature
        elif kind == "residual":
            ssd = np.maximum(var_i + var_t - 2.0 * cov, 0.0)          # best offset removed
            t_var = float(np.var(local[mask])) if n_tpl > 0 else 0.0
            msr = (ssd + np.maximum(n_tpl - n, 0.0) * t_var) / max(n_tpl, 1.0)
            ll = -0.5 * residual_effective_cells * msr / residual_sigma_m ** 2
        else:
            raise ValueError(f"unknown correlation likelihood {kind!r}")
        # windows that overlap the DEM too little are treated as the worst match
        worst = float(ll[enough].min()) if enough.any() else 0.0
        return np.where(enough, ll, worst), rho

    # ----- the seed's histogram measure ------------------------------------------------------------------
    def hist_loglik(self, rd, a, b, local, mask, method, bins, power, chunk=16384):
        """Seed measure for every particle: gather its patch from the rotated DEM (flat fancy indexing), two
        histograms, the compareHist formula. A patch that leaves the DEM gets weight 0, like the seed."""
        r_idx, c_idx = np.nonzero(mask)
        H, W = rd.image.shape
        off = (r_idx * W + (c_idx - self.grid.c0)).astype(np.int64)
        h1 = np.histogram(local[mask], bins=bins)[0].astype(float)
        img = rd.image.ravel().astype(np.float32)
        val = rd.valid.ravel() > 0
        ai = np.clip(np.floor(a + 0.5).astype(np.int64), 0, H - 1)
        bi = np.clip(np.floor(b + 0.5).astype(np.int64), 0, W - 1)
        base = ai * W + bi
        lo_off, hi_off = int(off.min()), int(off.max())
        out = np.empty(a.shape[0])
        for s in range(0, a.shape[0], chunk):
            bs = base[s:s + chunk]
            inside = (bs + lo_off >= 0) & (bs + hi_off < H * W)
            lin = np.where(inside, bs, -lo_off)[:, None] + off[None, :]
            ok = inside & val[lin].all(axis=1)
            h2 = batch_histograms(img[lin], None, bins)
            sim = hist_similarity(batch_compare_hist(h1, h2, method), method, mask.sum())
            out[s:s + chunk] = power * np.log(np.maximum(np.where(ok, sim, 0.0), 1e-300))
        return out

    # ----- all particles -----------------------------------------------------------------------------------
    def particle_loglik(self, xy, heading, local, mask, kind="zncc", headings_offsets=(0.0,), noise_m=0.05,
                        zncc_temperature=0.1, residual_sigma_m=0.1, residual_effective_cells=20.0,
                        min_overlap=0.6, hist_method=cv2.HISTCMP_CORREL, hist_bins=10, hist_power=1.0,
                        with_quality=False):
        """Log-likelihood (P,) of the local DEM (heights, mask in the local grid) for particles at world xy
        (P, 2) seeing it at `heading`. With several heading offsets the best one per particle is kept.
        Particles outside the DEM get -inf. with_quality=True also returns the regularised ZNCC (P,) of each
        particle's patch (the match quality, -1..1, whatever the likelihood)."""
        if kind not in LIKELIHOODS:
            raise ValueError(f"likelihood must be one of {LIKELIHOODS}, got {kind!r}")
        local = np.asarray(local, dtype=np.float64)
        mask = np.asarray(mask, dtype=bool) & np.isfinite(local)
        if local.shape != (self.grid.n_forward, self.grid.n_lateral) or mask.shape != local.shape:
            raise ValueError(f"local DEM shape {local.shape} does not match the grid "
                             f"({self.grid.n_forward}, {self.grid.n_lateral})")
        pix = self.world_to_pix(xy)
        ny, nx = self.heights.shape
        inside = (pix[:, 0] >= -0.5) & (pix[:, 1] >= -0.5) & (pix[:, 0] <= nx - 0.5) & (pix[:, 1] <= ny - 0.5)
        best = np.full(pix.shape[0], -np.inf)
        quality = np.full(pix.shape[0], -1.0)
        args = (noise_m, zncc_temperature, residual_sigma_m, residual_effective_cells, min_overlap)
        for off in headings_offsets:
            rd = self.rotated(heading + off)
            a, b = rd.to_canvas(pix)
            crop = self.crop_for(rd, np.where(inside, a, np.nan), np.where(inside, b, np.nan))
            rho = None
            if kind == "hist":
                ll = self.hist_loglik(rd, a, b, local, mask, hist_method, hist_bins, hist_power)
                if with_quality:
                    rho = self.loglik_map(rd, local, mask, "quality", *args, crop)[1]
            else:
                lmap, rho = self.loglik_map(rd, local, mask, kind, *args, crop)
                ll = _bilinear(lmap, a - crop[0], b - crop[2], float(lmap.min()))
            if with_quality:
                quality = np.maximum(quality, _bilinear(rho, a - crop[0], b - crop[2], 0.0))
            best = np.maximum(best, ll)
        ll = np.where(inside, best, -np.inf)
        return (ll, np.where(inside, quality, -1.0)) if with_quality else ll
