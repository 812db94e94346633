"""The shared value checks: what is a number, what is an integer, and the one wording of the error."""

import math

import numpy as np
import pytest

from dherbench.checks import as_integer, check_integer, is_integer, is_number


@pytest.mark.parametrize("value, number", [
    (0, True), (-2.5, True), (math.inf, True), (math.nan, True), (np.float32(1.5), True), (np.int64(3), True),
    (True, False), (np.True_, False), ("3", False), (None, False), ([1], False), (1j, False),
])
def test_a_number_is_any_real_but_a_bool(value, number):
    assert is_number(value) is number


@pytest.mark.parametrize("value, integer", [
    (3, 3), (20.0, 20), (np.int64(7), 7), (np.float64(4.0), 4), (-1, -1), (2**70, 2**70),
    (2.5, None), (math.inf, None), (math.nan, None), (True, None), (np.True_, None), ("3", None), (None, None),
])
def test_an_integer_is_a_whole_number_in_any_spelling(value, integer):
    assert as_integer(value) == integer and (integer is None or type(as_integer(value)) is int)


def test_check_integer_returns_an_int_and_words_every_refusal_alike():
    assert check_integer("epochs", 20.0) == 20 and type(check_integer("epochs", np.int64(2))) is int
    assert check_integer("seed", 0, minimum=0) == 0 and is_integer(1) and not is_integer(0)
    for value, shown in ((0, "0"), (2.5, "2.5"), (True, "True"), ("5", "'5'"), (None, "None")):
        with pytest.raises(ValueError) as error:
            check_integer("epochs", value)
        assert str(error.value) == f"epochs must be an integer >= 1, got {shown}"
    with pytest.raises(ValueError, match=r"^seed must be an integer >= 0, got -1$"):
        check_integer("seed", -1, minimum=0)
