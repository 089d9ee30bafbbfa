"""The compiled formatting loop behind the text writer: exact text, and clear errors for fields that
do not fit the record count."""
from __future__ import annotations

import numpy as np
import pytest

from modelgen.nl import _textformat
from modelgen.nl import textblocks as tb


def test_records_and_masks():
    n = 3
    text = tb.join([tb.const_block("v", n), tb.int_block([0, -12, 9_223_372_036_854_775_807]),
                    tb.masked(tb.const_block(" ", n), np.array([True, False, True])),
                    tb.masked(tb.number_block([0.1, 2.0, -1e-300]), np.array([True, False, True])),
                    tb.const_block("\n", n)], n)
    assert text == b"v0 0.1\nv-12\nv9223372036854775807 -1e-300\n"


def test_numbers_read_back_to_the_same_double():
    values = np.array([0.1, -0.0, 2.0**53, 2.0**53 + 2, 5e-324, 1.7976931348623157e308, 1 / 3, -7.0])
    text = tb.number_strings(values)
    assert text[:2] == ["0.1", "-0"] and text[-1] == "-7"
    assert np.array_equal(np.array([float(t) for t in text]).view(np.int64), values.view(np.int64))


@pytest.mark.parametrize("fields,message", [
    ([("i", np.zeros(2, dtype=np.int64), None, 0)], "field 'i' holds 16 bytes, 3 records need 24"),
    ([("f", np.zeros(3), np.ones(2, dtype=np.uint8), 0)], "mask of 2 bytes for 3 records"),
    ([("x", b"", None, 0)], "unknown field kind 'x'"),
])
def test_fields_that_do_not_fit_are_refused(fields, message):
    with pytest.raises(ValueError, match=message):
        _textformat.join(3, fields)


def test_negative_record_count_is_refused():
    with pytest.raises(ValueError, match="negative record count"):
        _textformat.join(-1, [])
