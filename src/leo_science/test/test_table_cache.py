"""The disk cache of the science tables (leo_science.table_cache) gives back exactly what a
fresh computation gives, and never fails a run."""

import dataclasses

import numpy as np
import pytest

from leo_science import flux, table_cache
from leo_science.brdf import SURFACES


@pytest.fixture
def cache(tmp_path, monkeypatch):
    monkeypatch.setenv('LEO_CACHE_DIR', str(tmp_path / 'cache'))
    return tmp_path / 'cache'


KAPPA = np.deg2rad(np.linspace(0.0, 89.9, 577))


def test_cached_table_is_the_fresh_table_bit_for_bit(cache):
    # Exact equality: the cache stores the computed node values themselves.
    model = SURFACES['ocean']
    fresh = flux.ReferenceFluxTable(model, cache=False)(KAPPA)
    first = flux.ReferenceFluxTable(model)(KAPPA)          # computes and stores
    assert len(list(cache.glob('ReferenceFluxTable-*.npy'))) == 1
    second = flux.ReferenceFluxTable(model)(KAPPA)         # reads
    np.testing.assert_array_equal(first, fresh)
    np.testing.assert_array_equal(second, fresh)


def test_a_kept_file_is_used_instead_of_computing(cache, monkeypatch):
    model = SURFACES['snow']
    flux.ReferenceFluxTable(model)
    calls = []
    monkeypatch.setattr(flux, 'reference_flux', lambda *a, **k: calls.append(1) / 0)
    flux.ReferenceFluxTable(model)
    assert calls == []


def test_the_key_follows_the_model_and_the_table(cache):
    model = SURFACES['vegetation']
    other = dataclasses.replace(model, **{dataclasses.fields(model)[0].name:
                                          getattr(model, dataclasses.fields(model)[0].name)
                                          * 1.01})
    flux.ReferenceFluxTable(model)
    flux.ReferenceFluxTable(other)
    flux.ReferenceFluxTable(model, spacing=np.deg2rad(1.0))
    assert len(list(cache.glob('ReferenceFluxTable-*.npy'))) == 3
    a = flux.ReferenceFluxTable(model)(KAPPA)
    b = flux.ReferenceFluxTable(other)(KAPPA)
    assert not np.array_equal(a, b)


def test_a_damaged_file_is_rebuilt(cache):
    model = SURFACES['lambertian']
    fresh = flux.ReferenceFluxTable(model, cache=False)(KAPPA)
    flux.ReferenceFluxTable(model)
    (path,) = cache.glob('ReferenceFluxTable-*.npy')
    path.write_bytes(path.read_bytes()[:40])               # cut short
    np.testing.assert_array_equal(flux.ReferenceFluxTable(model)(KAPPA), fresh)
    assert np.load(path).size > 100                         # written again, whole


def test_caching_off_or_unwritable_still_computes(tmp_path, monkeypatch):
    model = SURFACES['lambertian']
    fresh = flux.ReferenceFluxTable(model, cache=False)(KAPPA)
    monkeypatch.setenv('LEO_CACHE_DIR', '')
    assert table_cache.cache_dir() is None
    np.testing.assert_array_equal(flux.ReferenceFluxTable(model)(KAPPA), fresh)
    blocked = tmp_path / 'file'
    blocked.write_text('not a directory')
    monkeypatch.setenv('LEO_CACHE_DIR', str(blocked / 'cache'))
    np.testing.assert_array_equal(flux.ReferenceFluxTable(model)(KAPPA), fresh)


def test_ideal_array_tables_are_cached_too(cache, monkeypatch):
    model = SURFACES['ocean']
    flux.ideal_array_table.cache_clear()
    cached = flux.ideal_array_table(model, 'chebyshev', 3)(KAPPA)      # computes and stores
    assert len(list(cache.glob('_AlbedoTable-*.npy'))) == 1
    # The same table built without the cache: bit for bit.
    mu_i, _ = flux.quadrature_rule('chebyshev', 3)
    fresh = flux._AlbedoTable(lambda mu0: flux.ideal_array_flux(model, mu0, 'chebyshev', 3,
                                                                irradiance=1.0),
                              breaks=tuple(np.arccos(mu_i)))(KAPPA)
    np.testing.assert_array_equal(cached, fresh)
    # A second build, with the lru_cache emptied as in a fresh process, reads the file.
    flux.ideal_array_table.cache_clear()
    with monkeypatch.context() as patch:
        # (building only: beyond 89 deg the table calls the flux directly)
        patch.setattr(flux, 'ideal_array_flux', lambda *a, **k: 1 / 0)
        table = flux.ideal_array_table(model, 'chebyshev', 3)
    np.testing.assert_array_equal(table(KAPPA), fresh)
    flux.ideal_array_table.cache_clear()


def test_a_kept_array_of_another_shape_is_rebuilt(cache):
    model = SURFACES['lambertian']
    fresh = flux.ReferenceFluxTable(model, cache=False)(KAPPA)
    flux.ReferenceFluxTable(model)
    (path,) = cache.glob('ReferenceFluxTable-*.npy')
    np.save(path, np.ones(7))
    np.testing.assert_array_equal(flux.ReferenceFluxTable(model)(KAPPA), fresh)
    assert np.load(path).shape != (7,)


def test_unreadable_sources_turn_the_cache_off(cache, monkeypatch):
    model = SURFACES['lambertian']
    fresh = flux.ReferenceFluxTable(model, cache=False)(KAPPA)
    table_cache._source_digest.cache_clear()
    monkeypatch.setattr(table_cache, 'SOURCES', ('no_such_module.py',))
    try:
        np.testing.assert_array_equal(flux.ReferenceFluxTable(model)(KAPPA), fresh)
        assert not cache.exists() or not list(cache.glob('*.npy'))
    finally:
        table_cache._source_digest.cache_clear()
