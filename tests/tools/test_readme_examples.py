"""Runs every worked example in README.md, verbatim.

An example is a line starting with "$ build/qcar " inside a fenced block
tagged `sh`, with the lines it continues (a line ending in a backslash). They run in README order (a later one may use what an earlier
one wrote, as a reader following the README would), in a fresh directory
laid out like a clone: experiments/ is the source tree's (read only; no
example writes there), build/qcar is the binary under test and build/ is
where the examples write. Each must exit 0. The test also checks that every
command has an example.

Environment: QCAR (the binary) and QCAR_SOURCE_DIR, set by ctest.
"""
import os
import re
import shlex
import shutil
import subprocess
import tempfile
import unittest

QCAR = os.environ["QCAR"]
SOURCE = os.environ["QCAR_SOURCE_DIR"]
COMMANDS = ["fit", "eval", "identify", "sim", "compare", "sweep", "sweep merge", "bench", "paper", "identify-system",
            "predict"]


def readme_examples(text):
    """(line number, command line without '$ ') of every example."""
    examples = []
    in_sh = False
    continued = False  # the last example's line ended in a backslash
    for number, line in enumerate(text.splitlines(), start=1):
        fence = re.match(r"^```(\S*)\s*$", line)
        if fence:
            in_sh = not in_sh and fence.group(1) == "sh"
            continued = False
            continue
        if in_sh and continued:
            examples[-1] = (examples[-1][0], examples[-1][1][:-1] + " " + line.strip())
        elif in_sh and line.startswith("$ build/qcar "):
            examples.append((number, line[2:]))
        else:
            continue
        continued = examples[-1][1].endswith("\\")
    return examples


class ReadmeExamples(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        with open(os.path.join(SOURCE, "README.md")) as f:
            cls.examples = readme_examples(f.read())
        cls.dir = tempfile.mkdtemp(prefix="qcar-readme-")
        os.symlink(os.path.join(SOURCE, "experiments"), os.path.join(cls.dir, "experiments"))
        os.makedirs(os.path.join(cls.dir, "build"))
        os.symlink(QCAR, os.path.join(cls.dir, "build", "qcar"))

    @classmethod
    def tearDownClass(cls):
        shutil.rmtree(cls.dir, ignore_errors=True)

    def test_every_command_has_an_example(self):
        shown = {" ".join(shlex.split(command)[1:3]) for _, command in self.examples}
        for command in COMMANDS:
            self.assertTrue(any(s == command or s.split(" ")[0] == command and command != "sweep merge"
                                for s in shown), "no README example for qcar %s" % command)

    def test_examples_run(self):
        self.assertGreaterEqual(len(self.examples), len(COMMANDS))
        for number, command in self.examples:
            with self.subTest(line=number, command=command):
                argv = shlex.split(command)
                result = subprocess.run(argv, cwd=self.dir, stdin=subprocess.DEVNULL, capture_output=True,
                                        text=True, timeout=600)
                self.assertEqual(result.returncode, 0, "README.md:%d: %s\n%s%s" % (number, command, result.stdout,
                                                                                   result.stderr))


if __name__ == "__main__":
    unittest.main()
