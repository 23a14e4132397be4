"""What the Python tests share: the recap CLI they compare against, and its files read with
the standard library only (csv, json), independently of the module's own conversions."""

import csv
import json
import math
import os
import subprocess
import tempfile
import unittest

SOURCE_DIR = os.environ.get("RECAP_SOURCE_DIR", os.path.join(os.path.dirname(__file__), "..", ".."))
EXECUTABLE = os.environ.get("RECAP_EXECUTABLE", os.path.join(SOURCE_DIR, "build", "cli", "recap"))
PAPER = os.path.join(SOURCE_DIR, "scenarios", "paper-simulation.toml")


def run_cli(*args, check=True):
    """Runs `recap ARGS...`; returns the CompletedProcess (text mode)."""
    result = subprocess.run([EXECUTABLE, *args], capture_output=True, text=True)
    if check and result.returncode != 0:
        raise AssertionError(f"recap {' '.join(args)} exited {result.returncode}:\n{result.stderr}")
    return result


def read_json(path):
    with open(path) as f:
        return json.load(f)


def read_csv(path):
    """A CSV file as {column: list of cells (str)} in column order."""
    with open(path, newline="") as f:
        rows = list(csv.reader(f))
    header, body = rows[0], rows[1:]
    return {name: [row[i] for row in body] for i, name in enumerate(header)}


def cell_value(cell):
    """A CSV cell as the number it spells (empty: NaN), else the text itself."""
    if cell == "":
        return math.nan
    if cell in ("true", "false"):
        return cell == "true"
    try:
        return int(cell)
    except ValueError:
        pass
    try:
        return float(cell)
    except ValueError:
        return cell


def without(d, *keys):
    """A copy of dict `d` without `keys` (wall times differ between any two runs)."""
    return {k: v for k, v in d.items() if k not in keys}


class TempDirTestCase(unittest.TestCase):
    def setUp(self):
        self._tmp = tempfile.TemporaryDirectory(prefix="recap-python-test-")
        self.tmp = self._tmp.name

    def tearDown(self):
        self._tmp.cleanup()

    def assertColumnsEqualCsv(self, arrays, path, skip=()):
        """Every column of `path` is in `arrays`, in order, with the same values bit for bit."""
        expected = read_csv(path)
        self.assertEqual(list(arrays.keys()), list(expected.keys()))
        for name, cells in expected.items():
            if name in skip:
                continue
            got = arrays[name].tolist()
            self.assertEqual(len(got), len(cells), name)
            for i, (g, cell) in enumerate(zip(got, cells)):
                want = cell_value(cell)
                if isinstance(want, float) and math.isnan(want):
                    self.assertTrue(isinstance(g, float) and math.isnan(g), f"{name}[{i}]: {g!r}")
                else:
                    self.assertEqual(g, want, f"{name}[{i}]")
