"""Park Ranger: DEM-based discrete particle filter for absolute position (pure numpy, no rospy).

One particle per DEM cell (continuous world x, y, so sub-cell motion is kept), weights 1/N. Each update runs the
seed's loop: predict (odometry displacement since the last update, rotated into the map frame, plus motion
noise), weight by the likelihood of the local DEM at the odometry heading, estimate (weighted mean and
covariance, plus an ambiguity report), and residual resampling when neff = 1 / sum(w^2) of the L1-normalised
weights drops below N/2, after which every weight is 1/N again.

Unlike the original: weights are normalised to sum 1 (not L2), so neff is a real effective sample size and the
resampler draws from the whole DEM; motion is not truncated to whole cells; the first weighting already uses the
odometry heading; particles that leave the DEM get weight 0 instead of wrapping around.
"""
import math
from dataclasses import dataclass, field, fields

import numpy as np

from . import likelihood as lk
from .local_dem import make_local_grid


@dataclass
class ParkRangerConfig:
    likelihood: str = "residual"         # residual (benchmark default) | zncc | hist (the seed)
    hist_method: str = "correl"          # compareHist method for "hist": correl | chisqr | intersect | bhattacharyya
    hist_bins: int = 10
    hist_power: float = 1.0              # weight *= similarity ** power (1 = the seed)
    noise_m: float = 0.05                # local DEM height noise (ZNCC regulariser)
    zncc_temperature: float = 0.1        # log L = (rho - 1) / T
    residual_sigma_m: float = 0.1        # height residual noise for "residual"
    residual_effective_cells: float = 20.0   # independent cells per local DEM (tempering of the residual model)
    min_overlap: float = 0.6             # share of the local DEM that must fall on the map
    min_local_cells: int = 15            # fewer known local cells -> skip the measurement
    heading_offsets_deg: tuple = (0.0,)  # headings tried around the odometry heading (best kept per particle)
    motion_noise_frac: float = 0.05      # std of the prediction noise per metre travelled (each axis)
    motion_noise_min_m: float = 0.05     # std added at every prediction
    map_yaw_offset_rad: float = 0.0      # map heading = odometry heading + this
    resample_threshold: float = 0.5      # resample when neff < threshold * N
    min_match_quality: float = 0.45      # posterior-weighted ZNCC of the view below this = inconsistent view
    reset_after_inconsistent: int = 2    # that many inconsistent updates in a row -> restart from uniform (0 = never)
    ambiguity_radius_m: float = 2.0      # mass within this of the estimate ...
    ambiguity_min_mass: float = 0.6      # ... below this -> ambiguous
    ambiguity_max_std_m: float = 3.0     # or a position std above this -> ambiguous
    min_range_m: float = 0.5
    max_range_m: float = 10.0
    hfov_deg: float = 74.0
    seed: int = 0

    @classmethod
    def from_dict(cls, d):
        known = {f.name for f in fields(cls)}
        unknown = sorted(set(d) - known)
        if unknown:
            raise ValueError(f"unknown Park Ranger parameter(s) {unknown}")
        cfg = cls(**{k: (tuple(v) if k == "heading_offsets_deg" else v) for k, v in d.items()})
        cfg.validate()
        return cfg

    def validate(self):
        if self.likelihood not in lk.LIKELIHOODS:
            raise ValueError(f"likelihood must be one of {lk.LIKELIHOODS}, got {self.likelihood!r}")
        if self.hist_method not in lk.HIST_METHODS:
            raise ValueError(f"hist_method must be one of {sorted(lk.HIST_METHODS)}, got {self.hist_method!r}")
        for name in ("noise_m", "zncc_temperature", "residual_sigma_m", "residual_effective_cells"):
            if not getattr(self, name) > 0:
                raise ValueError(f"{name} must be positive")
        if not 0 < self.resample_threshold <= 1:
            raise ValueError("resample_threshold must be in (0, 1]")
        if len(self.heading_offsets_deg) == 0:
            raise ValueError("heading_offsets_deg needs at least one entry (0 = the odometry heading)")


@dataclass
class Estimate:
    x: float
    y: float
    cov: np.ndarray                       # 2x2 weighted covariance, m^2
    neff: float
    mass_near: float                      # weight within ambiguity_radius_m of (x, y)
    ambiguous: bool
    measured: bool                        # False when the local DEM was unusable (prediction only)
    resampled: bool
    iteration: int
    quality: float = float("nan")         # posterior-weighted ZNCC of the view at the particles (-1..1)
    inconsistent: bool = False            # quality < min_match_quality: the view does not fit the belief
    reset: bool = False                   # the filter restarted from the uniform prior in this update
    extra: dict = field(default_factory=dict)

    @property
    def std_m(self):
        return float(math.sqrt(max(np.linalg.eigvalsh(self.cov).max(), 0.0)))

    def reported_cov(self, ambiguous_variance_m2=1e4):
        """Covariance to publish: the weighted covariance, raised to at least ambiguous_variance_m2 in every
        direction when the fix is ambiguous (so a consumer's gate rejects it instead of trusting a wrong mode)."""
        cov = np.array(self.cov, dtype=float)
        if self.ambiguous:
            lo = float(np.linalg.eigvalsh(cov).min())
            cov = cov + np.eye(2) * max(ambiguous_variance_m2 - lo, 0.0)
        return cov


def residual_resample(weights, rng):
    """Indices of N particles by residual resampling of L1-normalised `weights` (N,): floor(N w) copies of each,
    the remainder drawn multinomially from the residual weights."""
    w = np.asarray(weights, dtype=float)
    n = w.size
    total = w.sum()
    if not np.isfinite(total) or total <= 0:
        raise ValueError("cannot resample: weights are not positive")
    w = w / total
    copies = np.floor(n * w).astype(np.int64)
    idx = np.repeat(np.arange(n), copies)
    rest = n - idx.size
    if rest > 0:
        resid = n * w - copies
        resid /= resid.sum()
        cdf = np.cumsum(resid)
        cdf[-1] = 1.0
        draws = np.searchsorted(cdf, rng.random(rest), side="right")
        idx = np.concatenate([idx, np.minimum(draws, n - 1)])
    return idx


class ParkRanger:
    def __init__(self, heights, cell_m, origin_xy=(0.0, 0.0), config=None):
        self.cfg = config or ParkRangerConfig()
        self.cfg.validate()
        self.grid = make_local_grid(cell_m, self.cfg.min_range_m, self.cfg.max_range_m, self.cfg.hfov_deg)
        self.matcher = lk.DemMatcher(heights, cell_m, origin_xy, self.grid)
        self.shape = self.matcher.heights.shape
        self.cell_m = float(cell_m)
        self.origin = np.asarray(origin_xy, dtype=float)
        self.rng = np.random.default_rng(self.cfg.seed)
        self.reset_uniform()

    # ----- state ---------------------------------------------------------------------------------------
    def reset_uniform(self):
        """One particle on every (valid) DEM cell centre, weights 1/N; forget the last odometry."""
        ny, nx = self.shape
        jj, ii = np.nonzero(self.matcher.valid)
        self.xy = np.stack([self.origin[0] + ii * self.cell_m, self.origin[1] + jj * self.cell_m], axis=1)
        self.n = self.xy.shape[0]
        self.w = np.full(self.n, 1.0 / self.n)
        self.last_odom = None
        self.iteration = 0
        self.quality = float("nan")
        self.bad_streak = 0

    @property
    def neff(self):
        return 1.0 / float(np.sum(self.w ** 2))

    def inside(self, xy):
        ny, nx = self.shape
        p = (xy - self.origin) / self.cell_m
        return (p[:, 0] >= -0.5) & (p[:, 1] >= -0.5) & (p[:, 0] <= nx - 0.5) & (p[:, 1] <= ny - 0.5)

    # ----- the loop ----------------------------------------------------------------------------------------
    def predict(self, odom_xy):
        odom_xy = np.asarray(odom_xy, dtype=float)
        if self.last_odom is None:
            self.last_odom = odom_xy
            return 0.0
        d = odom_xy - self.last_odom
        self.last_odom = odom_xy
        c, s = math.cos(self.cfg.map_yaw_offset_rad), math.sin(self.cfg.map_yaw_offset_rad)
        d_map = np.array([c * d[0] - s * d[1], s * d[0] + c * d[1]])
        dist = float(np.hypot(*d_map))
        sigma = self.cfg.motion_noise_min_m + self.cfg.motion_noise_frac * dist
        self.xy = self.xy + d_map + self.rng.normal(0.0, sigma, size=self.xy.shape)
        out = ~self.inside(self.xy)
        if out.any():
            self.w = np.where(out, 0.0, self.w)
        return dist

    def measure(self, odom_yaw, local_heights, local_mask):
        """Multiply the weights by the likelihood; returns False (weights untouched) for an unusable input."""
        local_heights = np.asarray(local_heights, dtype=float)
        want = (self.grid.n_forward, self.grid.n_lateral)
        if local_heights.shape != want or np.shape(local_mask) != want:
            raise ValueError(f"local DEM must be {want} (the local grid at the DEM cell size), "
                             f"got {local_heights.shape} and mask {np.shape(local_mask)}")
        mask = np.asarray(local_mask, dtype=bool) & np.isfinite(local_heights)
        if mask.sum() < self.cfg.min_local_cells:
            return False
        heading = float(odom_yaw) + self.cfg.map_yaw_offset_rad
        ll = self.matcher.particle_loglik(
            self.xy, heading, local_heights, mask, kind=self.cfg.likelihood,
            headings_offsets=tuple(math.radians(o) for o in self.cfg.heading_offsets_deg),
            noise_m=self.cfg.noise_m, zncc_temperature=self.cfg.zncc_temperature,
            residual_sigma_m=self.cfg.residual_sigma_m, residual_effective_cells=self.cfg.residual_effective_cells,
            min_overlap=self.cfg.min_overlap, hist_method=lk.HIST_METHODS[self.cfg.hist_method],
            hist_bins=self.cfg.hist_bins, hist_power=self.cfg.hist_power, with_quality=True)
        ll, q = ll
        with np.errstate(divide="ignore"):
            logw = np.log(self.w) + ll
        top = np.max(logw)
        if not np.isfinite(top):
            return False
        w = np.exp(logw - top)
        self.w = w / w.sum()
        self.quality = float(self.w @ q)
        return True

    def estimate(self):
        w = self.w
        mean = w @ self.xy
        d = self.xy - mean
        cov = (d * w[:, None]).T @ d
        near = float(w[np.einsum("ij,ij->i", d, d) <= self.cfg.ambiguity_radius_m ** 2].sum())
        std = math.sqrt(max(float(np.linalg.eigvalsh(cov).max()), 0.0))
        ambiguous = near < self.cfg.ambiguity_min_mass or std > self.cfg.ambiguity_max_std_m
        return mean, cov, near, ambiguous

    def resample_if_needed(self):
        if self.neff >= self.cfg.resample_threshold * self.n:
            return False
        idx = residual_resample(self.w, self.rng)
        self.xy = self.xy[idx]
        self.w = np.full(self.n, 1.0 / self.n)
        return True

    def update(self, odom_xy, odom_yaw, local_heights, local_mask):
        """One filter cycle. odom_xy/odom_yaw: filtered odometry (odom frame); local DEM from local_dem.py."""
        if not (np.all(np.isfinite(np.asarray(odom_xy, dtype=float))) and np.shape(odom_xy) == (2,)
                and math.isfinite(float(odom_yaw))):
            raise ValueError(f"odometry must be a finite (x, y) and yaw, got {odom_xy!r}, {odom_yaw!r}")
        if self.w.sum() <= 0 or not np.all(np.isfinite(self.w)):
            self.reset_uniform()
        self.predict(odom_xy)
        if self.w.sum() <= 0:        # every particle left the map: start over
            self.reset_uniform()
            self.last_odom = np.asarray(odom_xy, dtype=float)
        else:
            self.w = self.w / self.w.sum()
        self.quality = float("nan")
        measured = self.measure(odom_yaw, local_heights, local_mask)
        inconsistent = measured and not self.quality >= self.cfg.min_match_quality
        self.bad_streak = self.bad_streak + 1 if inconsistent else 0
        reset = False
        if inconsistent and 0 < self.cfg.reset_after_inconsistent <= self.bad_streak:
            # the belief no longer explains the views (a wrong mode after a bad view, a kidnap): start over
            last, it = self.last_odom, self.iteration
            self.reset_uniform()
            self.last_odom, self.iteration = last, it
            measured = self.measure(odom_yaw, local_heights, local_mask)
            inconsistent = measured and not self.quality >= self.cfg.min_match_quality
            reset = True
        mean, cov, near, ambiguous = self.estimate()
        neff = self.neff
        resampled = self.resample_if_needed()
        self.iteration += 1
        return Estimate(float(mean[0]), float(mean[1]), cov, neff, near, bool(ambiguous or inconsistent),
                        measured, resampled, self.iteration, quality=self.quality, inconsistent=bool(inconsistent),
                        reset=reset)

    # ----- output ------------------------------------------------------------------------------------------
    def weights_grid(self):
        """Sum of particle weights per DEM cell, (ny, nx), for display."""
        ny, nx = self.shape
        p = np.floor((self.xy - self.origin) / self.cell_m + 0.5).astype(np.int64)
        ok = (p[:, 0] >= 0) & (p[:, 1] >= 0) & (p[:, 0] < nx) & (p[:, 1] < ny)
        g = np.bincount(p[ok, 1] * nx + p[ok, 0], weights=self.w[ok], minlength=nx * ny)
        return g.reshape(ny, nx)
