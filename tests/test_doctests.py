"""The examples in the docstrings run and print what they say."""

import doctest
import importlib

import pytest

MODULES = [
    "camplace.model.geometry",
    "camplace.model.camera",
    "camplace.mapping.raster.count",
    "camplace.visibility.predict",
    "camplace.visibility.jumps",
    "camplace.optimise.candidates",
    "camplace.optimise.failure",
    "camplace.io.c3d.header",
    "camplace.config.units",
]


@pytest.mark.parametrize("name", MODULES)
def test_docstring_examples(name):
    module = importlib.import_module(name)
    result = doctest.testmod(module, optionflags=doctest.NORMALIZE_WHITESPACE)
    assert result.attempted > 0 and result.failed == 0
