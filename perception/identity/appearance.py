"""Appearance galleries of the identity layer: who a track looks like, over a whole game.

Every identity keeps a **gallery**: the mean appearance feature of the frames it was seen alone (a running
mean, then an exponential one at ``gallery_rate`` per frame: a slow update). Every track keeps a
**descriptor**: an exponential mean of its own recent features at ``track_rate`` (about a second at 10 Hz),
so that a tracker id swap shows up within a second as a descriptor that resembles another identity's
gallery. Features come from the tracker (``Tracks.features``: the unit mean of a match's view features,
only for matches that were not crowded). Both are compared by the cosine after **whitening** by the
running mean and covariance of every feature seen (centred only for the first ``whiten_min``): what every
crop shares (the court, the light) goes, and the directions in which the two kits differ — by far the
largest variance — weigh no more than the small ones that tell team-mates apart (skin, hair, shoes).

Once a gallery holds ``gallery_warm`` features it learns only from frames it can trust: its identity on a
track that has held it for ``gallery_hold_s``, no other track within ``gallery_isolation_m``, and a track
descriptor more like this gallery than any other by ``gallery_margin`` — so that a swap the layer did not
undo does not teach the gallery the other player.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["AppearanceParams", "Galleries"]


@dataclass(frozen=True)
class AppearanceParams:
    """The galleries' rates and gates (``perception.identity.layer.IdentityConfig`` holds them)."""

    track_rate: float = 0.1
    gallery_rate: float = 0.01
    gallery_warm: int = 50
    gallery_margin: float = 0.1
    gallery_hold_s: float = 3.0
    gallery_isolation_m: float = 1.0
    min_features: int = 3  # a descriptor of fewer features is not compared
    forget_s: float = 120.0  # a track descriptor unseen this long is dropped
    moment_rate: float = 1e-4  # the running mean and covariance weigh about the last 1 / this features
    whiten_min: int = 300  # features seen before the comparison is whitened (centred only before)
    whiten_growth: float = 3.0  # the whitening is computed again at whiten_min x 3, x 9, ... features seen
    whiten_floor: float = 1e-3  # eigenvalue floor of the whitening, relative to the largest


def _unit(v: np.ndarray) -> np.ndarray:
    n = float(np.linalg.norm(v))
    return v / n if n > 1e-12 else np.zeros_like(v)


class Galleries:
    """Per-identity galleries and per-track descriptors (see the module docstring)."""

    def __init__(self, params: AppearanceParams | None = None):
        self.p = params or AppearanceParams()
        self._mean: np.ndarray | None = None
        self._sum: np.ndarray | None = None  # exponentially weighted sums of the features and their products
        self._sq: np.ndarray | None = None
        self._weight = 0.0
        self._gal_cache: dict[int, np.ndarray] = {}  # identity -> its embedded gallery (this frame)
        self._white: np.ndarray | None = None  # (D, D) whitening (None: centred only)
        self._seen = 0
        self._white_at = float(self.p.whiten_min)  # features seen at the next update of the whitening
        self._gallery: dict[int, np.ndarray] = {}
        self._gallery_n: dict[int, int] = {}
        self._track: dict[int, np.ndarray] = {}
        self._track_n: dict[int, int] = {}
        self._track_t: dict[int, float] = {}

    @property
    def active(self) -> bool:
        """True once any feature was seen (the layer then assigns with appearance)."""
        return self._seen > 0

    def observe(self, t_s: float, features: dict[int, np.ndarray]) -> None:
        """This frame's features (track id -> (D,) unit vector): the running moments and the descriptors."""
        rows = {}
        for tid, f in features.items():
            f = np.asarray(f, np.float64).ravel()
            if self._sum is None or f.shape == self._sum.shape:  # another encoder's feature: not comparable
                rows[tid] = f
        if not rows:
            return
        batch = np.stack(list(rows.values()))
        if self._sum is None:
            self._sum, self._sq, self._weight = np.zeros(batch.shape[1]), np.zeros((batch.shape[1],) * 2), 0.0
            self._sq_frames, self._keep = [], 1.0
        keep = (1.0 - self.p.moment_rate) ** len(batch)  # exponential weights: ~1 / moment_rate features
        self._sum = keep * self._sum + batch.sum(axis=0)
        self._sq_frames.append(batch)
        self._weight = keep * self._weight + len(batch)
        self._seen += len(batch)
        self._keep *= keep
        if len(self._sq_frames) >= 10:
            self._fold()
        self._mean = self._sum / self._weight
        for tid, f in rows.items():
            n = self._track_n.get(tid, 0)
            a = max(self.p.track_rate, 1.0 / (n + 1))
            self._track[tid] = f.copy() if n == 0 else (1 - a) * self._track[tid] + a * f
            self._track_n[tid], self._track_t[tid] = n + 1, t_s
        for tid in [t for t, last in self._track_t.items() if t_s - last > self.p.forget_s]:
            del self._track[tid], self._track_n[tid], self._track_t[tid]
        if self._seen >= self._white_at:
            self._fold()
            self._white = self._whitening()
            self._white_at = max(self._white_at * self.p.whiten_growth, self.p.whiten_min)
        self._gal_cache = {}

    def _fold(self) -> None:
        """Add the buffered frames' feature products to the running second moment (decayed per block; an
        einsum, not a BLAS call: tiny products must not wake a thread pool)."""
        if self._sq_frames:
            batch = np.concatenate(self._sq_frames)
            self._sq = self._keep * self._sq + np.einsum("ni,nj->ij", batch, batch)
            self._sq_frames, self._keep = [], 1.0

    def _whitening(self) -> np.ndarray:
        """(D, D) map onto the principal axes of every feature seen, each scaled to unit variance (floored)."""
        cov = self._sq / self._weight - np.outer(self._mean, self._mean)
        ev, vec = np.linalg.eigh(cov)
        ev = np.maximum(ev, 0.0)
        return vec / np.sqrt(ev + self.p.whiten_floor * max(float(ev.max()), 1e-12))

    def _embed(self, v: np.ndarray) -> np.ndarray:
        """A feature in the compared space: centred, whitened once enough were seen, unit length."""
        d = v - self._mean
        return _unit(d if self._white is None else d @ self._white)

    def similarity(self, track_ids: list[int], identities: list[int]) -> np.ndarray:
        """(T, I) cosine (centred, whitened) of each track's descriptor to each identity's gallery; 0 where either is
        missing (a young descriptor, an identity without a gallery)."""
        out = np.zeros((len(track_ids), len(identities)))
        if self._mean is None or not track_ids or not identities:
            return out
        gal = np.stack([self._gallery_embedded(j) for j in identities])
        for i, tid in enumerate(track_ids):
            if self._track_n.get(tid, 0) >= self.p.min_features:
                out[i] = gal @ self._embed(self._track[tid])
        return out

    def _gallery_embedded(self, ident: int) -> np.ndarray:
        if ident not in self._gallery:
            return np.zeros_like(self._mean)
        if ident not in self._gal_cache:
            self._gal_cache[ident] = self._embed(self._gallery[ident])
        return self._gal_cache[ident]

    def learn(self, t_s: float, assigned: dict[int, int], features: dict[int, np.ndarray],
              xy: dict[int, np.ndarray], held_since: dict[int, float]) -> None:
        """Update the galleries of the identities whose tracks pass the gates (``assigned``: track id ->
        identity this frame; ``held_since``: identity -> when its track took it)."""
        p = self.p
        ids = list(self._gallery)
        for tid, ident in assigned.items():
            f = features.get(tid)
            if f is None or self._mean is None or np.asarray(f).size != self._mean.size:
                continue
            f = np.asarray(f, np.float64).ravel()
            n = self._gallery_n.get(ident, 0)
            if n == 0:
                self._gallery[ident], self._gallery_n[ident] = f.copy(), 1
                self._gal_cache.pop(ident, None)
                continue
            if n >= p.gallery_warm and (not self._agrees(tid, ident, ids) or not self._alone(tid, xy)
                                        or t_s - held_since.get(ident, t_s) < p.gallery_hold_s):
                continue
            a = max(p.gallery_rate, 1.0 / (n + 1))
            self._gallery[ident] = (1 - a) * self._gallery[ident] + a * f
            self._gallery_n[ident] = n + 1
            self._gal_cache.pop(ident, None)

    def _alone(self, tid: int, xy: dict[int, np.ndarray]) -> bool:
        others = [v for o, v in xy.items() if o != tid]
        if not others:
            return True
        d = xy[tid] - np.stack(others)
        return bool(np.all(np.hypot(d[:, 0], d[:, 1]) >= self.p.gallery_isolation_m))

    def _agrees(self, tid: int, ident: int, ids: list[int]) -> bool:
        """The track's descriptor is most like ``ident``'s gallery, by at least the margin."""
        if len(ids) < 2:
            return True
        sims = self.similarity([tid], ids)[0]
        order = np.argsort(-sims)
        return ids[order[0]] == ident and sims[order[0]] - sims[order[1]] >= self.p.gallery_margin
