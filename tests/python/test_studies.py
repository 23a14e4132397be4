"""recap.montecarlo, recap.tune and recap.estimate against the CLI's JSON files, and Ctrl-C."""

import math
import os
import signal
import time
import threading
import unittest

import recap
from support import PAPER, TempDirTestCase, cell_value, read_csv, read_json, run_cli, without


def write_study(folder, samples, name="study.toml"):
    """A small study around the paper's scene: target mass and friction uncertain."""
    path = os.path.join(folder, name)
    with open(path, "w") as f:
        f.write(f'''[study]
scenario = "{PAPER}"
samples = {samples}
seed = 7

[distributions]
"target.mass" = {{ dist = "uniform", min = 40.0, max = 60.0 }}
"contact.friction" = {{ dist = "uniform", min = 0.05, max = 0.2 }}
''')
    return path


class MonteCarloMatchesTheCli(TempDirTestCase):
    def test_summary_and_runs_equal_the_cli_files_for_another_thread_count(self):
        study = write_study(self.tmp, 6)
        out = os.path.join(self.tmp, "cli")
        run_cli("montecarlo", study, "--out", out, "--threads", "2", "--quiet")
        result = recap.montecarlo(study, threads=1)
        self.assertEqual(result.summary, read_json(os.path.join(out, "summary.json")))
        self.assertIsNone(result.folder)
        runs = read_csv(os.path.join(out, "runs.csv"))
        order = sorted(range(6), key=lambda i: int(runs["sample"][i]))
        sorted_runs = {k: [v[i] for i in order] for k, v in runs.items()}
        self.assertEqual(result.runs["sample"].tolist(), list(range(6)))
        self.assertColumnsEqualCsvColumns(result.runs, sorted_runs, skip=("wall_time_s",))

    def assertColumnsEqualCsvColumns(self, arrays, columns, skip):
        self.assertEqual(list(arrays), list(columns))
        for name, cells in columns.items():
            if name in skip:
                continue
            for g, cell in zip(arrays[name].tolist(), cells):
                want = cell_value(cell)
                if isinstance(want, float) and math.isnan(want):
                    self.assertTrue(math.isnan(g), name)
                else:
                    self.assertEqual(g, want, name)

    def test_a_result_folder_is_written_and_resumed_like_the_cli(self):
        study = write_study(self.tmp, 3)
        out = os.path.join(self.tmp, "py")
        first = recap.montecarlo(study, out=out)
        self.assertEqual(first.folder, out)
        self.assertEqual(read_json(os.path.join(out, "summary.json")), first.summary)
        # Everything finished: the second call runs nothing and reports the same.
        again = recap.montecarlo(study, out=out)
        self.assertEqual(again.summary, first.summary)
        self.assertEqual(again.runs["wall_time_s"].tolist(), first.runs["wall_time_s"].tolist())

    def test_the_error_estimate_equals_the_clis(self):
        study = write_study(self.tmp, 4)
        out = os.path.join(self.tmp, "cli")
        run_cli("montecarlo", study, "--out", out, "--error-estimate", "2", "--quiet")
        py_out = os.path.join(self.tmp, "py")
        result = recap.montecarlo(study, threads=1, out=py_out, error_estimate=2)
        self.assertEqual(result.error_estimate, read_json(os.path.join(out, "error_estimate.json")))
        with open(os.path.join(out, "error_estimate.csv")) as a, \
                open(os.path.join(py_out, "error_estimate.csv")) as b:
            self.assertEqual(a.read(), b.read())
        self.assertEqual(result.error_estimate_runs["sample"].tolist(), [1, 3])
        # A hundredth of the tolerances, and every sample within 1e-3 s at the defaults.
        for rtol, ref in zip(result.error_estimate_runs["rtol"].tolist(),
                             result.error_estimate_runs["reference_rtol"].tolist()):
            self.assertAlmostEqual(ref, rtol / 100, delta=1e-22)
        self.assertLess(result.error_estimate["capture_time_error_s"]["max"], 1e-3)
        self.assertIsNone(recap.montecarlo(study, threads=1).error_estimate)
        with self.assertRaises(ValueError) as caught:
            recap.montecarlo(study, error_estimate=5)
        self.assertIn("allowed 1 to 4", str(caught.exception))

    def test_a_bad_study_raises_input_error(self):
        path = os.path.join(self.tmp, "bad.study.toml")
        with open(path, "w") as f:
            f.write(f'[study]\nscenario = "{PAPER}"\nsamples = 0\nseed = 1\n')
        with self.assertRaises(recap.InputError) as caught:
            recap.montecarlo(path)
        self.assertIn("samples", str(caught.exception))


class CtrlCStopsCleanly(TempDirTestCase):
    def interrupt_after(self, seconds):
        timer = threading.Timer(seconds, os.kill, (os.getpid(), signal.SIGINT))
        timer.start()
        self.addCleanup(timer.cancel)

    def interrupt_when_rows(self, runs_csv, rows):
        # Ctrl-C once the study has written `rows` rows, whatever the machine's speed (a
        # fixed delay came close to the whole study's time once runs got faster).
        def watch():
            deadline = time.monotonic() + 120
            while time.monotonic() < deadline:
                try:
                    with open(runs_csv) as f:
                        if f.read().count("\n") > rows:  # the header and `rows` rows
                            break
                except FileNotFoundError:
                    pass
                time.sleep(0.002)
            os.kill(os.getpid(), signal.SIGINT)

        watcher = threading.Thread(target=watch, daemon=True)
        watcher.start()
        self.addCleanup(watcher.join)

    def test_ctrl_c_stops_a_study_keeps_whole_rows_and_the_study_resumes(self):
        samples = 60  # about 1.5 s on 2 threads: the interrupt comes after 2 of them
        study = write_study(self.tmp, samples)
        out = os.path.join(self.tmp, "interrupted")
        self.interrupt_when_rows(os.path.join(out, "runs.csv"), 2)
        with self.assertRaises(KeyboardInterrupt):
            recap.montecarlo(study, threads=2, out=out)
        with open(os.path.join(out, "runs.csv")) as f:
            lines = f.read().split("\n")
        self.assertEqual(lines[-1], "")  # no torn last row
        finished = len(lines) - 2
        self.assertLess(finished, samples)
        self.assertEqual(read_json(os.path.join(out, "summary.json"))["finished"], finished)
        resumed = recap.montecarlo(study, threads=2, out=out)
        self.assertEqual(resumed.summary["finished"], samples)
        self.assertEqual(resumed.runs["sample"].tolist(), list(range(samples)))

    def test_ctrl_c_stops_a_simulation(self):
        # RK4 at a 10 us step: millions of steps, far longer than the test waits.
        s = recap.Scenario.load(PAPER)
        s.set("integrator.name", "rk4")
        s.set("integrator.rk4_step", 1e-5)
        self.interrupt_after(0.3)
        with self.assertRaises(KeyboardInterrupt):
            recap.simulate(s)

    def test_ctrl_c_stops_a_tuning_run(self):
        self.interrupt_after(0.5)
        with self.assertRaises(KeyboardInterrupt):
            recap.tune(PAPER, max_evals=100000)


class TuneMatchesTheCli(TempDirTestCase):
    def test_tune_json_and_history_equal_the_cli_files(self):
        out = os.path.join(self.tmp, "tune")
        run_cli("tune", PAPER, "--params", "theta_h", "--max-evals", "6", "--out", out, "--quiet")
        result = recap.tune(PAPER, params=["theta_h"], max_evals=6)
        want = read_json(os.path.join(out, "tune.json"))
        self.assertEqual(without(result.summary, "wall_time_s"), without(want, "wall_time_s"))
        self.assertColumnsEqualCsv(result.history, os.path.join(out, "history.csv"),
                                   skip=("elapsed_s",))
        # Parameters by their scenario keys, metrics by the names of summary.json.
        self.assertIn("control.theta_h_deg", result.summary["best"]["parameters"])
        self.assertIn("capture_time_s", result.summary["best"])
        self.assertIsInstance(result.summary["best"]["captured"], bool)

    def test_robust_tuning_over_a_study_equals_the_cli(self):
        study = os.path.join(self.tmp, "small.study.toml")
        with open(study, "w") as f:
            f.write('[study]\nscenario = "%s"\nsamples = 4\nseed = 3\n[distributions]\n'
                    '"target.mass" = { dist = "uniform", min = 45.0, max = 55.0 }\n' % PAPER)
        out = os.path.join(self.tmp, "robust")
        run_cli("tune", PAPER, "--params", "control.k_h", "--study", study, "--robust", "2",
                "--max-evals", "3", "--out", out, "--quiet")
        result = recap.tune(PAPER, params=["k_h"], study=study, robust=2, max_evals=3)
        want = read_json(os.path.join(out, "tune.json"))
        self.assertEqual(without(result.summary, "wall_time_s"), without(want, "wall_time_s"))
        self.assertEqual(result.summary["best"]["samples"], 2)
        self.assertColumnsEqualCsv(result.history, os.path.join(out, "history.csv"),
                                   skip=("elapsed_s",))

    def test_a_landscape_equals_the_cli_grid(self):
        out = os.path.join(self.tmp, "grid")
        run_cli("tune", PAPER, "--landscape", "theta_h=20:60:3", "--out", out, "--quiet")
        result = recap.tune(PAPER, landscape={"theta_h": (20, 60, 3)})
        want = read_json(os.path.join(out, "tune.json"))
        self.assertEqual(without(result.summary, "wall_time_s"), without(want, "wall_time_s"))
        self.assertColumnsEqualCsv(result.history, os.path.join(out, "landscape.csv"),
                                   skip=("elapsed_s",))

    def test_bad_options_raise_naming_them(self):
        with self.assertRaises(ValueError) as caught:
            recap.tune(PAPER, params=["theta_x"])
        self.assertIn("theta_x", str(caught.exception))
        with self.assertRaises(ValueError) as caught:
            recap.tune(PAPER, algorithm="simplex")
        self.assertIn("simplex", str(caught.exception))


class EstimateMatchesTheCli(TempDirTestCase):
    def test_estimate_json_equals_the_cli_file(self):
        obs = os.path.join(self.tmp, "obs")
        run_cli("simulate", PAPER, "--observe", "50", "--out", obs, "--quiet")
        log = os.path.join(obs, "observations.csv")
        out = os.path.join(self.tmp, "estimate")
        # Mass alone, near the impacts only: a fit of about a second.
        run_cli("estimate", log, "--estimate", "mass", "--window-padding", "0.3", "--out", out,
                "--quiet")
        result = recap.estimate(log, estimate=["mass"], window_padding=0.3)
        want = read_json(os.path.join(out, "estimate.json"))

        def drop_times(d):
            if isinstance(d, dict):
                return {k: drop_times(v) for k, v in d.items() if "wall_time" not in k}
            return d

        self.assertEqual(drop_times(result.summary), drop_times(want))
        self.assertColumnsEqualCsv(result.residuals, os.path.join(out, "residuals.csv"))
        # Noise-free log of the paper's target: m_t = 50 kg recovered.
        self.assertAlmostEqual(result.summary["parameters"]["mass"]["value"], 50.0, delta=0.05)

    def test_bad_options_raise_naming_them(self):
        with self.assertRaises(ValueError) as caught:
            recap.estimate(os.path.join(self.tmp, "none.csv"), loss_scale=-1)
        self.assertIn("loss_scale", str(caught.exception))
        with self.assertRaises(ValueError) as caught:
            recap.estimate(os.path.join(self.tmp, "none.csv"), estimate="weight")
        self.assertIn("weight", str(caught.exception))


if __name__ == "__main__":
    unittest.main()
