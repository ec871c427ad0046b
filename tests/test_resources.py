"""Tests of panoconv.resources: sizes, the memory check."""

from __future__ import annotations

import pytest

from panoconv.errors import OptionError, ResourceError
from panoconv.resources import available_memory, check_memory, format_bytes, parse_size


class TestParseSize:
    @pytest.mark.parametrize(("text", "size"), [
        ("4G", 4 << 30), ("512M", 512 << 20), ("1.5GB", 3 << 29), ("2048", 2048),
        ("8 GiB", 8 << 30), (1000, 1000),
    ])
    def test_known_values(self, text, size) -> None:
        assert parse_size(text) == size

    @pytest.mark.parametrize("bad", ["lots", "-1G", "0", "", True, "4X"])
    def test_refused(self, bad) -> None:
        with pytest.raises(OptionError):
            parse_size(bad)


class TestCheckMemory:
    def test_within_and_over(self) -> None:
        assert check_memory({"a": 10, "b": 20}, limit=30) == 30
        with pytest.raises(ResourceError, match=r"about 3\.0 GB .*a 1\.0 GB, b 2\.0 GB"):
            check_memory({"a": 1 << 30, "b": 2 << 30}, limit=1 << 30)

    def test_need_and_limit_never_read_alike(self) -> None:
        with pytest.raises(ResourceError, match=r"about 4\.03 MB .* but 4\.00 MB"):
            check_memory({"a": (4 << 20) + 30_000}, limit=4 << 20)

    def test_default_limit_is_what_is_available(self) -> None:
        free = available_memory()
        assert free is not None and free > 0
        with pytest.raises(ResourceError, match="available"):
            check_memory({"everything": 1 << 50})


def test_format_bytes() -> None:
    assert format_bytes(1536 << 20) == "1.5 GB" and format_bytes(512) == "512 B"
    assert format_bytes(3 << 20) == "3.0 MB"
    assert format_bytes((4 << 20) + 30_000, 2) == "4.03 MB"
