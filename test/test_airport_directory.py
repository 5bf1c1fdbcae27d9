"""The world's airports read from airportsdata's CSV into arrays (bag/airport_directory.py,
issue 21 item 6): the same airports, codes, positions and elevations as the package's own
loader gives, and the look-ups the data path uses (docs/design.md s.9)."""

from __future__ import annotations

import numpy as np
import pytest

from hpcfoul_ros.bag.airport_directory import load_airport_directory
from hpcfoul_ros.core.constants import FT_M

airportsdata = pytest.importorskip('airportsdata')


def test_table_equals_the_packages_own_loader():
    ref = airportsdata.load('ICAO')  # reference: the package's dict keyed by ICAO
    d = load_airport_directory()
    assert len(d) == len(ref)
    assert d.icao.tolist() == [r['icao'] for r in ref.values()]
    assert d.iata.tolist() == [r['iata'] or '' for r in ref.values()]
    assert d.name.tolist() == [r['name'] for r in ref.values()]
    np.testing.assert_array_equal(d.latitude_deg, [float(r['lat']) for r in ref.values()])
    np.testing.assert_array_equal(d.longitude_deg, [float(r['lon']) for r in ref.values()])
    np.testing.assert_array_equal(
        d.elevation_m, np.array([float(r['elevation'] or 0.0) for r in ref.values()]) * FT_M)


def test_codes_are_found_case_insensitively_icao_before_iata():
    d = load_airport_directory()
    eham = d.find('EHAM')
    assert eham is not None and d.icao[eham] == 'EHAM'
    assert d.find('ams') == eham and d.find(' eham ') == eham
    assert d.find('ZZZZ9') is None and d.find('') is None
    row, km = d.nearest(float(d.latitude_deg[eham]), float(d.longitude_deg[eham]), 5.0)
    assert row == eham and km == pytest.approx(0.0, abs=1e-9)
