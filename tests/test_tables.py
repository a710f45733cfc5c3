"""The book's HTML tables: the same table renders to the same HTML, so nbval can check it."""

import pandas as pd
import pytest

from eecl_lite.tables import html_table


def frame() -> pd.DataFrame:
    return pd.DataFrame({"seed": [0, 1], "return": [123.456, 7.0], "steps": [100000, 2500]})


def test_same_table_renders_to_same_html_and_text():
    a, b = html_table(frame(), caption="c"), html_table(frame(), caption="c")
    assert a._repr_html_() == b._repr_html_()
    assert repr(a) == repr(b) == frame().to_string()
    assert "<table" in a._repr_html_() and "<caption>c</caption>" in a._repr_html_()


def test_numbers_formatted_with_precision_and_thousands():
    html = html_table(frame(), precision=1)._repr_html_()
    assert "123.5" in html and "100,000" in html and "123.456" not in html


def test_hidden_index_and_missing_values():
    html = html_table(frame().assign(extra=[None, 1.0]), index=False, na_rep="none")._repr_html_()
    assert "none" in html and "row_heading" not in html


def test_format_for_an_unknown_column_is_an_error():
    with pytest.raises(KeyError, match="no column"):
        html_table(frame(), formats={"retrun": "{:.1f}"})


def test_format_keys_are_the_columns_themselves_not_their_text():
    frame = pd.DataFrame({500_000: [1.234], "a": [2.0]})
    assert "1.23" in html_table(frame, formats={500_000: "{:.2f}"})._repr_html_()
    with pytest.raises(KeyError, match="no column"):
        html_table(frame, formats={"500000": "{:.2f}"})  # pandas would skip it silently


def test_index_values_show_as_set():
    html = html_table(pd.DataFrame({"x": [1.0, 2.0]}, index=[0.991027, 1234567.0]))._repr_html_()
    assert "0.991027" in html and "1234567" in html and "e+06" not in html
