"""TOA flux of a radiance field: the exact integral (Eq. 2) and quadrature estimates (Eqs. 3-4).

F = integral_0^{2 pi} integral_0^1 mu I(mu, phi) dmu dphi = 2 pi integral_0^1 mu I0(mu) dmu,
with I0 the azimuthal mean of the radiance (the m = 0 term of Eq. 3). Three estimates:

- :func:`reference_flux`: high-order integration over the whole hemisphere, the truth. The
  mu integral uses mu = s^2 (the RPV radiance behaves as mu^(k-1) at grazing view, so the
  integrand mu I ~ mu^k has an unbounded derivative at mu = 0; in s it is smooth enough) with
  Gauss-Legendre in s, and the azimuth integral uses the principal-plane symmetry (phi in
  [0, pi]) with Gauss-Legendre. The defaults (160 x 160 nodes) agree with a 320 x 320
  integration to better than 1e-5 relative for every surface (tested; the RPV hot spot is a
  cusp, which limits the convergence), 500 times finer than the 0.5 % requirement.
  :class:`ReferenceFluxTable` interpolates it in the Sun zenith for speed.
- :func:`ideal_array_flux`: an ideal quadrature array: N spacecraft at the abscissae of an
  N-point rule (Eq. 4), each with a perfect azimuthal average I0(mu_i).
- :func:`formation_flux`: what the formation's actual views give. Each companion in view
  supplies one radiance sample I(mu_m, phi_m); the principal-plane symmetry of the paper
  doubles it with the mirrored sample at -phi_m, and the pair's mean is the azimuthal average
  the formation can give at mu_m (for a surface symmetric about the principal plane the
  mirrored sample equals the original, so this adds no azimuthal information: the error of
  that single-azimuth estimate is what the azimuth sampling costs). The mu integral uses the
  interpolatory rule on the mu the formation actually has
  (:func:`leo_science.quadrature.interpolatory_weights_mu`), exact for a Lambertian surface
  from any single view. ``exact_azimuth=True`` replaces the samples by the true azimuthal
  means I0(mu_m), isolating what the zenith placement alone costs.

The paper's requirement: the albedo to within 0.5 % (Sec. 2), :data:`FLUX_REQUIREMENT`.
"""

from __future__ import annotations

import functools

import numpy as np
from scipy.interpolate import CubicSpline

from .brdf import SOLAR_IRRADIANCE_1AU, radiance
from .quadrature import interpolatory_weights_mu, quadrature_rule
from .table_cache import cached_values

#: Relative flux error the science requires (Sec. 2: "the albedo must be measured to within
#: 0.5% accuracy").
FLUX_REQUIREMENT = 0.005

#: Default node counts of the reference integration (mu via s = sqrt(mu), phi in [0, pi]).
REFERENCE_NODES_MU = 160
REFERENCE_NODES_PHI = 160
#: Azimuth nodes of the exact azimuthal mean at a given mu (Gauss-Legendre on [0, pi]).
AZIMUTH_NODES = 96
#: Two view cosines closer than this are one abscissa (their samples are averaged).
MERGE_TOL_MU = 1e-6


@functools.lru_cache(maxsize=64)
def _gauss(n, low, high):
    # Cached: the nodes are rebuilt for every step otherwise (Golub-Welsch, ~0.5 ms each).
    x, w = np.polynomial.legendre.leggauss(n)
    half = 0.5 * (high - low)
    nodes, weights = low + half * (x + 1.0), half * w
    nodes.flags.writeable = False
    weights.flags.writeable = False
    return nodes, weights


def azimuthal_mean(model, mu, mu0, irradiance=SOLAR_IRRADIANCE_1AU, n_phi=AZIMUTH_NODES):
    """I0(mu) = (1 / 2 pi) integral_0^{2 pi} I(mu, phi) dphi [W m^-2 sr^-1], broadcast.

    Uses the principal-plane symmetry: the mean over [0, pi] with ``n_phi`` Gauss nodes.
    """
    phi, w = _gauss(n_phi, 0.0, np.pi)
    mu = np.asarray(mu, dtype=float)[..., None]
    mu0 = np.asarray(mu0, dtype=float)[..., None]
    values = radiance(model, mu, phi, mu0, np.asarray(irradiance, dtype=float)[..., None])
    return values @ w / np.pi


def reference_flux(model, mu0, irradiance=SOLAR_IRRADIANCE_1AU, n_mu=REFERENCE_NODES_MU,
                   n_phi=REFERENCE_NODES_PHI):
    """The exact flux of Eq. (2) [W/m^2] by high-order integration, at Sun zenith cosines mu0."""
    mu0 = np.atleast_1d(np.asarray(mu0, dtype=float))
    s, ws = _gauss(n_mu, 0.0, 1.0)
    mu = s * s
    weight_mu = 2.0 * s * ws  # dmu = 2 s ds
    phi, wp = _gauss(n_phi, 0.0, np.pi)
    out = np.empty(mu0.shape)
    flat = mu0.reshape(-1)
    for start in range(0, flat.size, 64):  # bounded memory: 64 x n_mu x n_phi at a time
        chunk = flat[start:start + 64][:, None, None]
        values = radiance(model, mu[None, :, None], phi[None, None, :], chunk, irradiance)
        # 2 * integral over [0, pi] = integral over [0, 2 pi] (symmetry).
        out.reshape(-1)[start:start + 64] = 2.0 * np.einsum('kij,i,j->k', values,
                                                            weight_mu * mu, wp)
    return out


class _AlbedoTable:
    """A flux F(mu0) per unit irradiance, tabulated as the albedo F / mu0 in Sun zenith.

    Sun zenith nodes 0.5 deg apart up to ``FINE_FROM`` (75 deg) and 0.1 deg apart from there
    to ``kappa_max`` (89 deg), where the RPV albedo steepens as mu0^(k-1); cubic splines
    between the ``breaks`` (Sun zenith angles [rad] where the albedo has a kink). Beyond
    ``kappa_max`` the flux is computed directly.
    """

    FINE_FROM = np.deg2rad(75.0)

    def __init__(self, flux_per_irradiance, spacing: float = np.deg2rad(0.5),
                 kappa_max: float = np.deg2rad(89.0), breaks=(), cache_parts=None):
        self._direct = flux_per_irradiance
        self.kappa_max = kappa_max
        edges = np.unique(np.concatenate([[0.0, self.FINE_FROM, kappa_max],
                                          [b for b in breaks if 0.0 < b < kappa_max]]))
        self._edges = edges
        segments = []
        for low, high in zip(edges[:-1], edges[1:]):
            step = spacing if high <= self.FINE_FROM + 1e-12 else spacing / 5.0
            count = max(4, int(np.ceil((high - low) / step)) + 1)
            segments.append(np.linspace(low, high, count))
        kappa_all = np.concatenate(segments)

        def flux_at_nodes():
            # The albedo F / (mu0 E0) is the smoother function (constant for a Lambertian).
            return flux_per_irradiance(np.cos(kappa_all)) / np.cos(kappa_all)

        if cache_parts is None:
            albedo_all = flux_at_nodes()
        else:     # the same numbers every run: kept on disk (leo_science.table_cache)
            albedo_all = cached_values(type(self).__name__, (
                *cache_parts, tuple(edges.tolist()), float(spacing), float(kappa_max)),
                flux_at_nodes, shape=kappa_all.shape)
        self._splines = []
        start = 0
        for kappa in segments:
            self._splines.append(CubicSpline(kappa, albedo_all[start:start + kappa.size]))
            start += kappa.size

    def __call__(self, kappa, irradiance=SOLAR_IRRADIANCE_1AU):
        """Flux [W/m^2] at Sun zenith angle(s) ``kappa`` [rad] (< 90 deg)."""
        kappa = np.asarray(kappa, dtype=float)
        clipped = np.minimum(kappa, self.kappa_max)
        segment = np.clip(np.searchsorted(self._edges, clipped, side='right') - 1, 0,
                          len(self._splines) - 1)
        albedo = np.empty(kappa.shape)
        for index, spline in enumerate(self._splines):
            here = segment == index
            if np.any(here):
                albedo[here] = spline(clipped[here])
        flux = albedo * np.cos(kappa)
        steep = kappa > self.kappa_max
        if np.any(steep):
            flux = np.where(steep, 0.0, flux)
            flux[steep] = self._direct(np.cos(kappa[steep]))
        return flux * irradiance


class ReferenceFluxTable(_AlbedoTable):
    """The reference flux of one surface, tabulated in Sun zenith and interpolated.

    Within 2e-5 relative of the direct integration (tested). Use :func:`reference_table` to
    share one table per surface.
    """

    def __init__(self, model, spacing: float = np.deg2rad(0.5),
                 kappa_max: float = np.deg2rad(89.0), cache: bool = True):
        self.model = model
        super().__init__(lambda mu0: reference_flux(model, mu0, irradiance=1.0), spacing,
                         kappa_max, cache_parts=(model, REFERENCE_NODES_MU,
                                                 REFERENCE_NODES_PHI) if cache else None)


@functools.lru_cache(maxsize=None)
def reference_table(model) -> ReferenceFluxTable:
    """The shared :class:`ReferenceFluxTable` of a surface model (built once per process
    from the disk cache, :mod:`leo_science.table_cache`; ~1 s to compute)."""
    return ReferenceFluxTable(model)


@functools.lru_cache(maxsize=None)
def ideal_array_table(model, rule='gauss-legendre', n=3) -> _AlbedoTable:
    """:func:`ideal_array_flux` of a surface tabulated in Sun zenith (within 2e-5, tested).

    The ideal array's flux depends on the Sun zenith only; its azimuthal means have a kink
    where the Sun zenith equals an abscissa's view zenith (the RPV hot spot), so the splines
    break there.
    """
    mu_i, _ = quadrature_rule(rule, n)
    return _AlbedoTable(lambda mu0: ideal_array_flux(model, mu0, rule, n, irradiance=1.0),
                        breaks=tuple(np.arccos(mu_i)),
                        cache_parts=('ideal', model, rule, n, AZIMUTH_NODES))


def ideal_array_flux(model, mu0, rule='gauss-legendre', n=3, irradiance=SOLAR_IRRADIANCE_1AU):
    """Flux estimate [W/m^2] of an ideal N-point quadrature array (Eq. 4), perfect azimuths."""
    mu_i, w_i = quadrature_rule(rule, n)
    mean = azimuthal_mean(model, mu_i, np.asarray(mu0, dtype=float)[..., None],
                          np.asarray(irradiance, dtype=float)[..., None])
    return 2.0 * np.pi * (mean * mu_i) @ w_i


def _merged_nodes(mu):
    """Distinct abscissae of ``mu`` (means of clusters closer than MERGE_TOL_MU) and, for
    each input, the index of its abscissa."""
    order = np.argsort(mu)
    keep = np.concatenate([[True], np.diff(mu[order]) > MERGE_TOL_MU])
    groups = np.empty(mu.size, dtype=int)
    groups[order] = np.cumsum(keep) - 1
    return np.bincount(groups, mu) / np.bincount(groups), groups


def formation_weights(mu_views, valid) -> np.ndarray:
    """Weights w (K, M) of the formation's views: F = 2 pi sum_m w_m I0(mu_m) per step.

    The interpolatory rule for the weight function mu on the abscissae of the views that
    count (:func:`leo_science.quadrature.interpolatory_weights_mu`); views that do not count
    get 0; views closer in mu than :data:`MERGE_TOL_MU` form one abscissa and share its
    weight equally (their samples are averaged); rows without any view are NaN. The weights
    depend on the geometry only, so one set serves every surface.
    """
    mu_views = np.asarray(mu_views, dtype=float)
    valid = np.asarray(valid, dtype=bool)
    weights = np.zeros(mu_views.shape)
    count = valid.sum(axis=1)
    weights[count == 0] = np.nan
    # Steps with the same set of valid companions share one batched solve.
    for pattern in np.unique(valid[count > 0], axis=0):
        rows = np.flatnonzero(np.all(valid == pattern, axis=1))
        columns = np.flatnonzero(pattern)
        mu_rows = mu_views[np.ix_(rows, columns)]
        distinct = np.all(np.diff(np.sort(mu_rows, axis=1), axis=1) > MERGE_TOL_MU, axis=1)
        for row, mu_row in zip(rows[~distinct], mu_rows[~distinct]):
            nodes, groups = _merged_nodes(mu_row)
            node_weights = interpolatory_weights_mu(nodes)
            weights[row, columns] = node_weights[groups] / np.bincount(groups)[groups]
        if distinct.any():
            weights[np.ix_(rows[distinct], columns)] = interpolatory_weights_mu(mu_rows[distinct])
    return weights


def formation_flux(model, mu0, mu_views, phi_views, valid, irradiance=SOLAR_IRRADIANCE_1AU,
                   exact_azimuth=False, weights=None):
    """The formation's flux estimate [W/m^2] from its actual views, per sample.

    Parameters
    ----------
    model : a surface model of :mod:`leo_science.brdf`
    mu0 : array_like, (K,)
        Sun zenith cosine at the target.
    mu_views, phi_views : array_like, (K, M)
        View zenith cosine and view azimuth [rad] of each of M companions.
    valid : array_like of bool, (K, M)
        Which views count (in band).
    exact_azimuth : bool
        Use the true azimuthal mean at each mu instead of the single (doubled) sample.
    weights : array_like, (K, M), optional
        :func:`formation_weights` of these views, if already computed.

    Returns
    -------
    ndarray, (K,)
        NaN where no view counts.
    """
    mu0 = np.asarray(mu0, dtype=float)
    mu_views = np.asarray(mu_views, dtype=float)
    phi_views = np.asarray(phi_views, dtype=float)
    if weights is None:
        weights = formation_weights(mu_views, valid)
    e0 = np.broadcast_to(np.asarray(irradiance, dtype=float), mu0.shape)[:, None]
    if exact_azimuth:
        samples = azimuthal_mean(model, mu_views, mu0[:, None], e0)
    else:
        # The paper doubles each sample with its mirror image at -phi; every model of
        # leo_science.brdf is symmetric about the principal plane (it depends on cos phi), so
        # the pair's mean is the sample itself and one evaluation gives it.
        samples = radiance(model, mu_views, phi_views, mu0[:, None], e0)
    # Views that do not count have weight 0 (their samples may be anything finite).
    samples = np.where(np.asarray(valid, dtype=bool), samples, 0.0)
    return 2.0 * np.pi * np.sum(weights * samples, axis=1)


def relative_error(estimate, reference):
    """(estimate - reference) / reference."""
    return (np.asarray(estimate) - np.asarray(reference)) / np.asarray(reference)
