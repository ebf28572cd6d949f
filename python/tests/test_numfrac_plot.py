"""The plotting module on tiny CSV files: each figure writes a whole PNG, the fragments fit recovers an exact
power law, and bad input gets one line naming the file and line with exit status 2.

usage: python3 python/tests/test_numfrac_plot.py   (exit status 77: matplotlib is missing, nothing to test)
"""
import importlib.util
import os
import struct
import subprocess
import sys
import tempfile
import unittest

PYTHON_DIR = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..")


def run_module(*args):
    env = dict(os.environ, PYTHONPATH=PYTHON_DIR, PYTHONDONTWRITEBYTECODE="1")
    return subprocess.run([sys.executable, "-m", "numfrac_plot", *args], env=env, capture_output=True, text=True)


def write(path, text):
    with open(path, "w") as f:
        f.write(text)


class Png:
    def __init__(self, path):
        with open(path, "rb") as f:
            self.data = f.read()
        self.width, self.height = struct.unpack(">II", self.data[16:24])

    def valid(self):
        return (self.data[:8] == b"\x89PNG\r\n\x1a\n" and self.data[12:16] == b"IHDR"
                and self.data[-8:-4] == b"IEND" and len(self.data) > 20000)


def power_law_run(directory, tau=1.5, prefactor=1000.0):
    """fragment_sizes.csv with 5 bins per decade from 1 kg whose densities are exactly prefactor m^-tau at
    each bin's fragments (3 of one mass per bin), 4 bins in the fit and a single bin outside it."""
    ratio = 10 ** 0.2
    sizes = ["mass_low,mass_high,count,density,in_fit"]
    fragments = ["rank,particles,mass,x,y,z,smallest_global_id"]
    for k in range(5):
        low = ratio ** (k - 0.5)
        mass = ratio ** k
        sizes.append("%.17g,%.17g,3,%.17g,%d" % (low, low * ratio, prefactor * mass ** -tau, 1 if k else 0))
        for _ in range(3):
            fragments.append("%d,%d,%.17g,0,0,0,%d" % (len(fragments) - 1, round(mass), mass, len(fragments)))
    write(os.path.join(directory, "fragment_sizes.csv"), "\n".join(sizes) + "\n")
    write(os.path.join(directory, "fragments.csv"), "\n".join(fragments) + "\n")


class Figures(unittest.TestCase):
    def setUp(self):
        self.tmp = tempfile.TemporaryDirectory()
        self.dir = self.tmp.name

    def tearDown(self):
        self.tmp.cleanup()

    def test_fragments_figure_is_a_png_and_fits_the_exponent(self):
        power_law_run(self.dir, tau=1.5)
        done = run_module("fragments", "--time", "0.015", "--step", "12404", "--dimension", "2", self.dir)
        self.assertEqual(done.returncode, 0, done.stderr)
        png = os.path.join(self.dir, "fragment_sizes.png")
        self.assertTrue(Png(png).valid())
        self.assertGreaterEqual(Png(png).width, 600)
        self.assertFalse(os.path.exists(png + ".tmp"))
        self.assertIn("15 fragments, tau = 1.500000 over 0.80 decades (4 bins)", done.stdout)

    def test_fragments_fit_in_process(self):
        sys.path.insert(0, PYTHON_DIR)
        from numfrac_plot import core, fragments

        power_law_run(self.dir, tau=5.0 / 3.0, prefactor=7.0)
        bins = core.read_csv(os.path.join(self.dir, "fragment_sizes.csv"), fragments.SIZES_COLUMNS)
        listed = core.read_csv(os.path.join(self.dir, "fragments.csv"), fragments.FRAGMENTS_COLUMNS)
        masses = [f["mass"] for f in listed]
        fit = fragments.fit_power_law(bins, fragments.bin_centres(bins, masses))
        self.assertAlmostEqual(fit.exponent, 5.0 / 3.0, places=12)
        self.assertAlmostEqual(fit.prefactor, 7.0, places=10)
        self.assertEqual(fit.bins, 4)

    def test_accuracy_figure_is_a_png(self):
        write(os.path.join(self.dir, "accuracy.csv"),
              "case,law,particles,dt_fraction,relative_error,wall_seconds\n"
              "static_tip,euler_bernoulli,5,0.5,1.0e-12,0.07\nstatic_tip,euler_bernoulli,10,0.5,1.1e-12,0.13\n"
              "frequency_1,euler_bernoulli,5,0.1,3.0e-3,1.4\nfrequency_1,euler_bernoulli,10,0.1,5.9e-4,3.3\n")
        done = run_module("accuracy", self.dir)
        self.assertEqual(done.returncode, 0, done.stderr)
        self.assertTrue(Png(os.path.join(self.dir, "accuracy.png")).valid())

    def test_calving_figures_are_pngs(self):
        write(os.path.join(self.dir, "calving_sizes.csv"),
              "volume_low,volume_high,count,density\n1,1.585,6,10.2\n1.585,2.512,3,3.2\n2.512,3.981,0,0\n"
              "3.981,6.31,1,0.43\n")
        write(os.path.join(self.dir, "calving_fit.csv"),
              "model,samples,v_min,exponent,exponent_uncertainty,cutoff,cutoff_uncertainty,log_likelihood\n"
              "power_law,10,1,2.1,0.35,inf,0,-8.5\ncutoff,10,1,1.9,0.5,8.0,6.0,-8.2\n")
        write(os.path.join(self.dir, "calving.csv"),
              "step,time,glacier_particles,icebergs,icebergs_calved,calved_volume,iceberg_volume,debris_volume,"
              "calving_rate,front,largest_iceberg,largest_iceberg_volume\n"
              "200,1.0,100,0,0,0,0,0,0,50.0,0,0\n400,2.0,90,1,1,10,9,1,10,45.0,7,9\n"
              "600,3.0,80,2,2,20,18,2,10,40.0,7,9\n")
        for figure in ("calving_sizes", "calving_history"):
            done = run_module(figure, self.dir)
            self.assertEqual(done.returncode, 0, done.stderr)
            self.assertTrue(Png(os.path.join(self.dir, figure + ".png")).valid())

    def test_fretting_figures_are_pngs(self):
        cycles = ["cycle,time,normal_load,tangential_force_amplitude,displacement_amplitude,slip_amplitude,"
                  "dissipated_energy,broken_bonds,broken_in_cycle,crack_depth"]
        loops = ["cycle,step,time,displacement,tangential_force,normal_load"]
        for k in range(1, 4):
            cycles.append("%d,%g,6.9,0.03,5e-5,4.9e-5,%g,%d,1,%g" % (k, 1e-5 + 2e-5 * k, 1e-7 * k, 2 * k, 1e-5 * k))
            for n in range(40):
                x = 5e-5 * __import__("math").sin(2 * 3.14159265 * n / 40)
                loops.append("%d,%d,%g,%g,%g,6.9" % (k, 40 * k + n, 1e-6 * n, x, 0.03 if n < 20 else -0.03))
        write(os.path.join(self.dir, "fretting.csv"), "\n".join(cycles) + "\n")
        write(os.path.join(self.dir, "fretting_loops.csv"), "\n".join(loops) + "\n")
        for figure in ("fretting_loops", "fretting_cycles"):
            done = run_module(figure, self.dir)
            self.assertEqual(done.returncode, 0, done.stderr)
            self.assertTrue(Png(os.path.join(self.dir, figure + ".png")).valid())
        self.assertIn("3 loops", run_module("fretting_loops", self.dir).stdout)

    def test_bad_csv_is_one_line_naming_file_and_line(self):
        power_law_run(self.dir)
        path = os.path.join(self.dir, "fragment_sizes.csv")
        with open(path, "a") as f:
            f.write("1,2,three,4,0\n")
        done = run_module("fragments", self.dir)
        self.assertEqual(done.returncode, 2)
        self.assertEqual(done.stderr,
                         "numfrac_plot: %s: line 7: column count: expected a finite number, found 'three'\n" % path)
        self.assertFalse(os.path.exists(os.path.join(self.dir, "fragment_sizes.png")))

    def test_missing_csv_is_named(self):
        done = run_module("fragments", self.dir)
        self.assertEqual(done.returncode, 2)
        missing = os.path.join(self.dir, "fragment_sizes.csv")
        self.assertIn(missing + ": cannot read: No such file or directory", done.stderr)


if __name__ == "__main__":
    if importlib.util.find_spec("matplotlib") is None:
        print("matplotlib is not installed for %s: nothing to test" % sys.executable)
        sys.exit(77)
    unittest.main()
