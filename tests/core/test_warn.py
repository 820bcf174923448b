"""Warnings collected for a report or a command: the asked-for category kept, others passed on."""

from __future__ import annotations

import warnings

import pytest

from ogdenfit.core.warn import recorded_warnings


class Mine(UserWarning):
    pass


def test_only_the_category_is_collected_and_the_others_pass_on():
    with warnings.catch_warnings(record=True) as outside:
        warnings.simplefilter("always")
        with recorded_warnings(Mine) as caught:
            warnings.warn("kept", Mine, stacklevel=1)
            warnings.warn("kept", Mine, stacklevel=1)  # repeats are kept
            warnings.warn("passed on", RuntimeWarning, stacklevel=1)
        assert caught == ["kept", "kept"]
    assert [(w.category, str(w.message)) for w in outside] == [(RuntimeWarning, "passed on")]


def test_others_pass_through_the_callers_filters():
    with warnings.catch_warnings(record=True) as outside:
        warnings.simplefilter("ignore", RuntimeWarning)
        with recorded_warnings(Mine) as caught:
            warnings.warn("dropped by the caller's filter", RuntimeWarning, stacklevel=1)
        assert caught == []
    assert outside == []


def test_the_list_is_filled_when_the_block_raises_or_returns():
    def early() -> list[str]:
        with recorded_warnings() as caught:
            warnings.warn("before the return", UserWarning, stacklevel=1)
            return caught
        raise AssertionError("not reached")  # pragma: no cover

    assert early() == ["before the return"]
    with pytest.raises(KeyError), recorded_warnings() as caught:
        warnings.warn("before the error", UserWarning, stacklevel=1)
        raise KeyError("boom")
    assert caught == ["before the error"]
