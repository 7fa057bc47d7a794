"""The command-line tool on image files: render -> solve prints the true place; too few stars is a clear error."""
import re

import cv2
import numpy as np

from ezrassor_autonomy.cosmic_gps import cli


def test_cli_render_then_solve(tmp_path, capsys):
    path = str(tmp_path / "sky.png")
    assert cli.main(["render", path, "--lat", "-33.86", "--lon", "151.21", "--time", "2026-08-01T12:00:00Z",
                     "--fov", "25", "--body", "moon", "--seed", "2", "--false-stars", "1"]) == 0
    capsys.readouterr()
    assert cli.main(["solve", path, "--time", "2026-08-01T12:00:00Z", "--fov", "25", "--body", "moon"]) == 0
    out = capsys.readouterr().out
    lat = float(re.search(r"latitude\s+([-+\d.]+)", out).group(1))
    lon = float(re.search(r"longitude\s+([-+\d.]+)", out).group(1))
    assert abs(lat + 33.86) < 0.002 and abs(lon - 151.21) < 0.002
    assert "matched" in out and re.search(r"\d+ matched of \d+ detected", out)
    assert re.search(r"error\s+\d+ m", out)


def test_cli_too_few_stars(tmp_path, capsys):
    path = str(tmp_path / "dark.png")
    cv2.imwrite(path, np.random.default_rng(0).normal(40, 4, (480, 640)).clip(0).astype(np.uint16))
    assert cli.main(["solve", path, "--time", "2026-08-01T12:00:00Z", "--fov", "20"]) == 2
    assert "too few stars" in capsys.readouterr().err
