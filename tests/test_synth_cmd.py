"""Tests of ``panoconv synth`` (cli/synth_cmd.py): the options a user sees."""

from __future__ import annotations

import panoconv


class TestSynthCmd:
    def test_mono_is_a_mono_equirect_of_the_eye(self, run_cli, tmp_path) -> None:
        code, out, _ = run_cli("synth", tmp_path / "m.exr", "--mono", "--eye", "left",
                               "--width", 32, "--samples", 1)
        assert code == 0 and "equirect mono 32×16" in out and "eye left" in out
        assert panoconv.read_image(tmp_path / "m.exr").shape == (16, 32, 3)

    def test_message_names_rays_and_eyes(self, run_cli, tmp_path) -> None:
        code, out, _ = run_cli("synth", tmp_path / "c.exr", "--width", 16, "--samples", 1,
                               "--convergence", "1.5")
        assert code == 0 and "convergence 1.5 m, eyes left and right" in out
        info = panoconv.read_image_info(tmp_path / "c.exr").attributes
        assert "convergence 1.5 m" in info["panoconv:synth"]

    def test_contradictions_are_one_line_usage_errors(self, run_cli, tmp_path) -> None:
        for args, flag in ((("--mono", "--layout", "tb"), "--layout 'tb'"),
                           (("--eye", "right"), "--eye 'right'"),
                           (("--probe", "--pole-merge", "cos"), "--pole-merge")):
            code, _, err = run_cli("synth", tmp_path / "x.exr", "--width", 16, *args)
            assert code == 2 and flag in err and err.count("\n") == 1, err
        assert list(tmp_path.iterdir()) == []
