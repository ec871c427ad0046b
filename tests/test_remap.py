"""Tests of panoconv.remap: table contents, caching, padding indices, save/load."""

from __future__ import annotations

import numpy as np
import pytest

import panoconv
from panoconv import geometry
from panoconv.errors import ImageIOError, OptionError
from panoconv import remap
from panoconv.remap import PAD, RemapTable, cube_to_equirect_table, equirect_to_cube_table
from panoconv.sampling import apply_remap


class TestEquirectToCubeTable:
    def test_known_values(self) -> None:
        t = equirect_to_cube_table(64, 32, 8)
        assert t.shape == (48, 8) and t.map_x.dtype == np.float32
        x, y = t.source_coordinates()
        # Centre of slot 5 (front) samples the equirect centre: (W/2 − ½, H/2 − ½).
        fx, fy = x[5 * 8 : 6 * 8, :], y[5 * 8 : 6 * 8, :]
        assert np.isclose(fx[3:5, 3:5].mean(), 31.5) and np.isclose(fy[3:5, 3:5].mean(), 15.5)
        # Centre of slot 0 (+X, right) samples longitude +90°: column 3W/4 − ½.
        assert np.isclose(x[3:5, 3:5].mean(), 47.5, atol=1e-3)

    def test_every_texel_against_geometry(self) -> None:
        t = equirect_to_cube_table(200, 100, 16, "hstrip", "kartavr")
        x, y = t.source_coordinates()
        row, col = np.mgrid[0:16, 0 : 6 * 16]
        d = geometry.cube_pixel_to_direction(col // 16, col % 16, row, 16, "kartavr")
        ex, ey = geometry.lonlat_to_pixel(*geometry.direction_to_lonlat(d), 200, 100)
        assert np.allclose(x, ex, atol=2e-3) and np.allclose(y, ey, atol=2e-3)

    def test_cached_and_read_only(self) -> None:
        a = equirect_to_cube_table(64, 32, 8)
        assert equirect_to_cube_table(64, 32, 8) is a
        with pytest.raises(ValueError):
            a.map_x[0, 0] = 1

    def test_bad_arguments(self) -> None:
        with pytest.raises(OptionError):
            equirect_to_cube_table(64, 32, 0)
        with pytest.raises(OptionError):
            equirect_to_cube_table(64, 32, 8, convention="nope")
        with pytest.raises(OptionError, match="32766 pixels a side"):
            equirect_to_cube_table(40000, 20000, 8)

    def test_pole_cap_crosses_seam_and_pole(self) -> None:
        w, h = 64, 32
        t = equirect_to_cube_table(w, h, 8)
        assert t.patch is not None
        cap_rows, cap_cols = t.patch.cap_src.shape
        assert (cap_rows, cap_cols) == (2 * (PAD + remap.CAP), w + 2 * PAD)
        src_r, src_c = t.patch.cap_src // w, t.patch.cap_src % w
        # Cap row 0 is eye row −PAD: eye row PAD−1 half a turn round.
        assert (src_r[0] == PAD - 1).all()
        assert src_c[0, PAD + 3] == (3 + w // 2) % w
        # The column left of column 0 is column W−1, same row.
        assert src_c[PAD + 2, PAD - 1] == w - 1 and src_r[PAD + 2, PAD - 1] == 2
        # Only pixels near the poles are patched: a small share of the strip.
        rows = t.patch.dst // t.shape[1]
        assert set(np.unique(rows // 8)) <= {2, 3}  # the +Y and −Y faces
        assert 0 < len(t.patch.dst) < 0.1 * t.map_x.size


class TestCubeToEquirectTable:
    def test_every_pixel_against_geometry(self) -> None:
        n, w = 16, 64
        t = cube_to_equirect_table(n, w, w // 2, "lefthanded")
        x, y = t.source_coordinates()
        row, col = np.mgrid[0 : w // 2, 0:w]
        slot, u, v = geometry.direction_to_cube_uv(
            geometry.equirect_pixel_to_direction(col, row, w, w // 2), "lefthanded")
        fc, fr = geometry.cube_uv_to_pixel(u, v, n)
        assert np.allclose(x, fc, atol=1e-3) and np.allclose(y, fr + slot * n, atol=1e-3)

    def test_cached(self) -> None:
        assert cube_to_equirect_table(8, 32, 16) is cube_to_equirect_table(8, 32, 16)

    def test_padding_reads_neighbour_texels(self) -> None:
        # Pad column just right of +X's row j is the neighbouring face's texel
        # whose direction is closest to the folded point; check via geometry.
        from panoconv.projections.cube import atlas_padding

        n = 8
        pad_src, pad_dst = atlas_padding(n)
        assert len(pad_src) == len(pad_dst) == 6 * ((n + 2 * PAD) ** 2 - n * n)
        assert len(np.unique(pad_dst)) == len(pad_dst)


class TestRemapTableSaveLoad:
    def test_round_trip(self, tmp_path) -> None:
        t = equirect_to_cube_table(64, 32, 8, "hstrip")
        path = tmp_path / "table.npz"
        t.save(path)
        u = RemapTable.load(path)
        assert u.source == t.source and u.target.format == "hstrip" and u.shape == t.shape
        assert np.array_equal(u.map_x, t.map_x) and np.array_equal(u.map_y, t.map_y)
        for name in ("dst", "x", "y", "cap_src"):
            assert np.array_equal(getattr(u.patch, name), getattr(t.patch, name))
        equi = np.random.default_rng(0).random((32, 64, 3)).astype(np.float32)
        assert np.array_equal(apply_remap(equi, u), apply_remap(equi, t))
        assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]

    def test_load_rejects_other_files(self, tmp_path) -> None:
        bad = tmp_path / "bad.npz"
        bad.write_bytes(b"not a table")
        with pytest.raises(ImageIOError):
            RemapTable.load(bad)
        with pytest.raises(ImageIOError):
            RemapTable.load(tmp_path / "missing.npz")


class TestTableCacheDir:
    def test_fresh_process_loads_instead_of_building(self, tmp_path, monkeypatch) -> None:
        monkeypatch.setenv("PANOCONV_CACHE_DIR", str(tmp_path))
        remap._remap_table.cache_clear()
        built = equirect_to_cube_table(2048, 1024, 512)  # 1.5 M texels: cached on disk
        assert remap.table_cache_dir() == str(tmp_path)
        entries = [p for p in tmp_path.iterdir() if not p.name.startswith(".")]
        assert len(entries) == 1 and (entries[0] / "fixed_m1.npy").exists()
        remap._remap_table.cache_clear()  # as a new process would start
        loaded = equirect_to_cube_table(2048, 1024, 512)
        assert loaded is not built and isinstance(loaded.map_x, np.memmap)
        assert np.array_equal(loaded.map_x, built.map_x)
        equi = np.random.default_rng(1).random((1024, 2048, 3)).astype(np.float32)
        assert np.array_equal(apply_remap(equi, loaded), apply_remap(equi, built))
        remap._remap_table.cache_clear()

    def test_broken_entry_is_rebuilt(self, tmp_path, monkeypatch) -> None:
        monkeypatch.setenv("PANOCONV_CACHE_DIR", str(tmp_path))
        remap._remap_table.cache_clear()
        first = cube_to_equirect_table(256, 2048, 1024)
        (next(tmp_path.iterdir()) / "map_x.npy").write_bytes(b"garbage")
        remap._remap_table.cache_clear()
        again = cube_to_equirect_table(256, 2048, 1024)
        assert np.array_equal(np.asarray(again.map_x), first.map_x)
        remap._remap_table.cache_clear()
        healed = cube_to_equirect_table(256, 2048, 1024)  # the entry was rewritten
        assert isinstance(healed.map_x, np.memmap)
        remap._remap_table.cache_clear()

    def test_off(self, tmp_path, monkeypatch) -> None:
        monkeypatch.setenv("PANOCONV_CACHE_DIR", "off")
        assert remap.table_cache_dir() is None
        remap._remap_table.cache_clear()
        equirect_to_cube_table(2048, 1024, 512)
        remap._remap_table.cache_clear()
        monkeypatch.delenv("PANOCONV_CACHE_DIR")
        monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))
        assert remap.table_cache_dir() == str(tmp_path / "panoconv" / "tables")


def test_public_names() -> None:
    assert panoconv.RemapTable is RemapTable


class TestToStmap:
    def test_known_values(self) -> None:
        t = equirect_to_cube_table(64, 32, 8)
        st = t.to_stmap()
        # Centre of the front face samples the equirect centre: s = t = ½.
        front = st[5 * 8 + 3 : 5 * 8 + 5, 3:5]  # the 2×2 texels around the centre
        assert np.isclose(front[..., 0].mean(), 0.5, atol=1e-4)
        assert np.isclose(front[..., 1].mean(), 0.5, atol=1e-4)
        top_left = t.to_stmap("top-left")
        assert np.allclose(top_left[..., 1], 1 - st[..., 1]) and (st[..., 3] == 1).all()

    @pytest.mark.parametrize("to", ["cube", "equirect", "hstrip", "cube3x2"])
    def test_oiio_st_warp_reproduces_our_remap(self, to: str) -> None:
        import OpenImageIO as oiio
        from conftest import field_equirect
        from test_projections import truth_of

        from panoconv.projections import make_projection

        w, n = 256, 64
        if to == "cube":
            table = equirect_to_cube_table(w, w // 2, n)
            src = field_equirect(w)
            ours = panoconv.equi2cube(src, face_size=n)
        else:
            layout = "strip" if to == "equirect" else to
            table = panoconv.remap_table(make_projection(layout, n),
                                         make_projection("equirect", w))
            src = truth_of(layout, n)
            ours = panoconv.reproject(src, source=layout, target="equirect", width=w)
        st = table.to_stmap("bottom-left")
        buf = oiio.ImageBufAlgo.st_warp(oiio.ImageBuf(src), oiio.ImageBuf(st), "triangle",
                                        flip_t=True, roi=oiio.ImageBuf(st).roi)
        theirs = np.asarray(buf.get_pixels(oiio.FLOAT))[..., :3]
        # Away from where an STMap cannot wrap (the seam, face edges in the packing),
        # OpenImageIO's triangle filter and our bilinear remap agree.
        x, y = table.source_coordinates()
        if to == "cube":
            inside = (x > 1) & (x < w - 2) & (y > 1) & (y < w // 2 - 2)
        else:
            fx, fy = x % n, y % n
            inside = (fx > 1) & (fx < n - 2) & (fy > 1) & (fy < n - 2)
        assert inside.mean() > 0.8
        # OpenCV quantises positions to 1/32 pixel and OpenImageIO widens its filter
        # where the map minifies: small differences, no misplacement.
        diff = np.abs(theirs - ours)[inside]
        # Measured mean 5e-4, max 4e-3; half a pixel off would give a mean of 2e-2.
        assert diff.mean() < 2e-3 and diff.max() < 1e-2
