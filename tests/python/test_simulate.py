"""recap.Scenario and recap.simulate against `recap simulate` on the paper's scenario."""

import concurrent.futures
import gc
import math
import os
import threading
import time
import unittest

import numpy as np

import recap
from support import PAPER, TempDirTestCase, read_json, run_cli, without

# A variant of the paper's scene, so that set() is exercised: the README's offset, and an
# integer for a real-valued key.
OVERRIDES = [("target.offset", 0.015), ("control.theta_h_deg", 30)]


class SimulateMatchesTheCli(TempDirTestCase):
    @classmethod
    def setUpClass(cls):
        import tempfile

        cls._cli_dir = tempfile.TemporaryDirectory(prefix="recap-python-cli-")
        cls.out = os.path.join(cls._cli_dir.name, "run")
        args = []
        for key, value in OVERRIDES:
            args += ["--set", f"{key}={value}"]
        run_cli("simulate", PAPER, *args, "--out", cls.out, "--quiet")
        cls.cli_summary = read_json(os.path.join(cls.out, "summary.json"))
        scenario = recap.Scenario.load(PAPER)
        for key, value in OVERRIDES:
            scenario.set(key, value)
        cls.scenario = scenario
        cls.full = recap.simulate(scenario, output="full")

    @classmethod
    def tearDownClass(cls):
        cls._cli_dir.cleanup()

    def test_every_metric_equals_the_cli_summary_bit_for_bit(self):
        got = without(self.full.summary, "wall_time_s")
        want = without(self.cli_summary, "wall_time_s")
        self.assertEqual(sorted(got), sorted(want))
        for key in want:
            self.assertEqual(got[key], want[key], key)
        self.assertEqual(self.full.outcome, want["outcome"])
        self.assertEqual(self.full.capture_time_s, want["capture_time_s"])

    def test_metrics_output_gives_the_same_summary_without_the_series(self):
        metrics = recap.simulate(self.scenario)  # output="metrics" by default
        self.assertEqual(without(metrics.summary, "wall_time_s"),
                         without(self.cli_summary, "wall_time_s"))
        self.assertIsNone(metrics.timeseries)
        self.assertIsNone(metrics.events)

    def test_timeseries_has_the_csv_columns_with_units_and_the_same_numbers(self):
        self.assertColumnsEqualCsv(self.full.timeseries, os.path.join(self.out, "timeseries.csv"))
        ts = self.full.timeseries
        self.assertIn("target_spin_deg_s", ts)
        self.assertEqual(ts["t_s"].dtype, np.float64)
        self.assertEqual(ts["contact_1"].dtype, np.int64)
        self.assertEqual(ts["phase"].dtype.kind, "U")
        # The phase column is written straight into numpy's cells: the array numpy's own
        # conversion of the same strings gives.
        np.testing.assert_array_equal(ts["phase"], np.array(list(ts["phase"]), dtype=str))
        self.assertEqual(ts["phase"].dtype, np.array(list(ts["phase"]), dtype=str).dtype)

    def test_timeseries_arrays_outlive_their_result_and_are_writable(self):
        # The numeric columns are the C++ vectors themselves, kept alive by each array.
        result = recap.simulate(self.scenario, output="full")
        t, spin = result.timeseries["t_s"], result.timeseries["target_spin_deg_s"]
        want_t, want_spin = t.copy(), spin.copy()
        del result
        gc.collect()
        recap.simulate(self.scenario, output="full")  # reuses freed memory, if any was freed
        np.testing.assert_array_equal(t, want_t)
        np.testing.assert_array_equal(spin, want_spin)
        self.assertTrue(t.flags.writeable)
        t[0] = -1.0
        self.assertEqual(t[0], -1.0)

    def test_events_have_the_csv_columns_and_one_row_per_impact(self):
        self.assertColumnsEqualCsv(self.full.events, os.path.join(self.out, "events.csv"))
        self.assertEqual(len(self.full.events["impact"]), self.full.summary["physical_impacts"])

    def test_a_path_works_as_a_scenario_and_set_changes_the_run(self):
        plain = recap.simulate(PAPER)
        self.assertEqual(plain.summary["scenario"], recap.Scenario.load(PAPER).to_dict())
        # The paper's scene captures after 12 impacts; the overrides change the run.
        self.assertEqual(plain.outcome, "CAPTURED")
        self.assertNotEqual(plain.summary["capture_time_s"], self.cli_summary["capture_time_s"])
        self.assertEqual(self.scenario["target.offset"], 0.015)
        self.assertEqual(self.scenario.get("control.theta_h_deg"), 30)


class BadInputRaisesNamingTheKey(TempDirTestCase):
    def cli_message(self, assignment):
        result = run_cli("simulate", PAPER, "--set", assignment, "--out",
                         os.path.join(self.tmp, "never"), check=False)
        self.assertEqual(result.returncode, 2)
        prefix = "recap: error: "
        self.assertTrue(result.stderr.startswith(prefix), result.stderr)
        return result.stderr[len(prefix):].rstrip("\n")

    def test_an_unknown_key_names_it_and_suggests_the_nearest_one_as_the_cli_does(self):
        s = recap.Scenario.load(PAPER)
        with self.assertRaises(recap.InputError) as caught:
            s.set("control.theta_hh_deg", 30)
        message = str(caught.exception)
        self.assertIn("control.theta_hh_deg", message)
        self.assertIn("control.theta_h_deg", message)  # the suggestion
        self.assertEqual(caught.exception.key, "control.theta_hh_deg")
        self.assertEqual(message, self.cli_message("control.theta_hh_deg=30"))

    def test_a_value_out_of_range_names_the_key_and_the_range_as_the_cli_does(self):
        s = recap.Scenario.load(PAPER)
        with self.assertRaises(ValueError) as caught:  # recap.InputError is a ValueError
            s.set("control.theta_h_deg", 120)
        self.assertIsInstance(caught.exception, recap.InputError)
        self.assertIn("control.theta_h_deg", str(caught.exception))
        self.assertEqual(str(caught.exception), self.cli_message("control.theta_h_deg=120"))

    def test_a_value_of_the_wrong_type_names_the_key(self):
        s = recap.Scenario.load(PAPER)
        with self.assertRaises(recap.InputError) as caught:
            s.set("integrator.name", 3)
        self.assertIn("integrator.name", str(caught.exception))
        self.assertEqual(str(caught.exception), self.cli_message("integrator.name=3"))
        with self.assertRaises(TypeError) as caught:
            s.set("target.mass", object())
        self.assertIn("target.mass", str(caught.exception))
        with self.assertRaises(recap.InputError):
            s.set("target.mass", math.nan)

    def test_a_failed_set_leaves_the_scenario_unchanged(self):
        s = recap.Scenario.load(PAPER)
        before = s.hash
        with self.assertRaises(recap.InputError):
            s.set("target.mass", -1.0)
        self.assertEqual(s.hash, before)
        self.assertEqual(s["target.mass"], 50)

    def test_a_missing_file_and_a_bad_output_raise(self):
        with self.assertRaises(recap.InputError) as caught:
            recap.Scenario.load(os.path.join(self.tmp, "missing.toml"))
        self.assertIn("missing.toml", str(caught.exception))
        with self.assertRaises(ValueError) as caught:
            recap.simulate(PAPER, output="everything")
        self.assertIn("everything", str(caught.exception))


def variants():
    out = []
    for theta_h in (20, 30, 40, 50):
        s = recap.Scenario.load(PAPER)
        s.set("control.theta_h_deg", theta_h)
        out.append(s)
    return out


class ThreadsRunSimulationsInParallel(unittest.TestCase):
    def test_a_threaded_loop_gives_the_serial_loops_results(self):
        scenarios = variants()
        serial = [without(recap.simulate(s).summary, "wall_time_s") for s in scenarios]
        with concurrent.futures.ThreadPoolExecutor(max_workers=2) as pool:
            threaded = list(pool.map(lambda s: without(recap.simulate(s).summary, "wall_time_s"),
                                     scenarios))
        self.assertEqual(threaded, serial)
        # The variants differ, so equal lists are not a coincidence of one result.
        self.assertEqual(len({repr(r["capture_time_s"]) for r in serial}), len(serial))

    def test_python_code_runs_while_a_simulation_runs(self):
        # With the GIL held for the whole run, the main thread could not wake up from its
        # sleeps until the simulation finished (a few wake-ups at most).
        started = threading.Event()

        def work():
            started.set()
            recap.simulate(PAPER, output="full")

        worker = threading.Thread(target=work)
        worker.start()
        started.wait()
        wakeups = 0
        while worker.is_alive():
            time.sleep(0.002)
            wakeups += 1
        worker.join()
        self.assertGreater(wakeups, 5)


if __name__ == "__main__":
    unittest.main()
