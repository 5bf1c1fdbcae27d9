"""The one ISO-8601 parser (core/isotime.py; docs/design.md s.13)."""

from __future__ import annotations

import datetime as dt
import re

import numpy as np
import pytest

from hpcfoul_ros.core.errors import HpcFoulError
from hpcfoul_ros.core.isotime import parse_iso_ns, parse_iso_ns_array

# 2026-07-01T00:00:00Z = 20635 days after 1970-01-01 (20635 * 86400 s)
JULY_1_NS = 20635 * 86400 * 10**9


def test_date_alone_is_midnight_utc_and_z_is_utc():
    assert parse_iso_ns('2026-07-01') == JULY_1_NS
    assert parse_iso_ns('2026-07-01T00:00:00Z') == JULY_1_NS
    assert parse_iso_ns('2026-07-01T00:00:00') == JULY_1_NS


def test_an_offset_is_kept():
    # 02:00 at +02:00 is midnight UTC; 20:00 the day before at -04:00 too
    assert parse_iso_ns('2026-07-01T02:00:00+02:00') == JULY_1_NS
    assert parse_iso_ns('2026-06-30T20:00:00-04:00') == JULY_1_NS


def test_microseconds_are_exact_integers():
    ns = parse_iso_ns('2026-07-01T00:00:00.123457Z')
    assert ns == JULY_1_NS + 123_457_000
    assert isinstance(ns, int)
    assert int(float(ns) / 1e9 * 1e9) != ns  # what a float round trip would have lost


def test_refusal_names_the_field():
    with pytest.raises(HpcFoulError, match="--at: 'yesterday' is not an ISO-8601"):
        parse_iso_ns('yesterday', '--at')


# ------------------------------------------------------------------ the column form
def test_column_form_keeps_offsets_z_and_nanoseconds():
    texts = ['2026-07-01T00:00:00Z', '2026-07-01T02:00:00+02:00', '2026-06-30T20:00-04:00',
             '2026-07-01T01:30:00.000000001+0130', '2026-07-01 00:00:00,5', '2026-07-01',
             '2026-07-01T00:00:00.1234567891Z']
    ns = parse_iso_ns_array(np.array(texts))
    assert ns.dtype == np.int64
    assert ns.tolist() == [JULY_1_NS, JULY_1_NS, JULY_1_NS, JULY_1_NS + 1,
                           JULY_1_NS + 500_000_000, JULY_1_NS, JULY_1_NS + 123_456_789]
    # the single form is the column form of one text
    assert [parse_iso_ns(t) for t in texts] == ns.tolist()
    # bytes (as the Parquet reader hands ASCII text over) read the same
    assert parse_iso_ns_array(np.array(texts).astype('S')).tolist() == ns.tolist()


def test_column_form_agrees_with_calendar_arithmetic_over_many_stamps():
    # reference: the standard library's calendar (datetime) on microsecond stamps with
    # offsets, 2,000 seeded cases over 1970-2100
    rng = np.random.default_rng(21)
    epoch = dt.datetime(1970, 1, 1, tzinfo=dt.UTC)
    texts, want = [], []
    for _ in range(2000):
        utc = epoch + dt.timedelta(microseconds=int(rng.integers(0, 130 * 365 * 86400 * 10**6)))
        minutes = int(rng.integers(-14 * 60, 14 * 60 + 1))
        local = utc.astimezone(dt.timezone(dt.timedelta(minutes=minutes)))
        texts.append(local.isoformat(sep=str(rng.choice(['T', ' ']))))
        delta = utc - epoch
        want.append((delta.days * 86400 + delta.seconds) * 10**9 + delta.microseconds * 1000)
    assert parse_iso_ns_array(texts).tolist() == want


def test_column_form_names_field_and_row_of_a_bad_text():
    good = '2026-07-01T00:00:00Z'
    for bad in ('yesterday', '2026-02-29', '2026-07-01T24:00', '2026-07-01T05:00:00+',
                '2026-07-01Z', '2026-07-01T05:00:00.Z', '2026-7-01', '2026-07-01T05:00:00é'):
        with pytest.raises(HpcFoulError, match=rf'^column ts: row 3: {re.escape(repr(bad))} '):
            parse_iso_ns_array([good, good, bad, good], 'column ts')
        with pytest.raises(HpcFoulError, match='is not an ISO-8601'):
            parse_iso_ns(bad)


def test_column_form_empty_cells():
    assert parse_iso_ns_array(['', ' 2026-07-01 '], 'column ts', empty=-1).tolist() == [
        -1, JULY_1_NS]
    with pytest.raises(HpcFoulError, match="column ts: row 1: ''"):
        parse_iso_ns_array(['', '2026-07-01'], 'column ts')
    assert parse_iso_ns_array(np.array([], dtype=str)).size == 0
