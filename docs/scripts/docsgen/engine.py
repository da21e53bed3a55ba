"""Runs the engine's CLI, once per (binary, arguments): outputs are cached under out/docs/."""

import hashlib
import json
import shlex
import shutil
import subprocess
import sys
import time
from pathlib import Path


class EngineError(RuntimeError):
    pass


class Engine:
    def __init__(self, binary, cache, quiet=False):
        self.binary = Path(binary).resolve()
        if not self.binary.is_file():
            raise EngineError(f"no engine binary at {self.binary} (cargo build --release -p stresslet-cli)")
        self.cache = Path(cache)
        self.root = Path(__file__).resolve().parents[3]
        self.quiet = quiet
        h = hashlib.sha256()
        with open(self.binary, "rb") as f:
            for block in iter(lambda: f.read(1 << 20), b""):
                h.update(block)
        self.build = h.hexdigest()[:16]
        self.names = {}  # cached directory -> the name a user would give it
        self.composed = {}  # path of a file `scratch` wrote -> the hash of its content
        self.commands = []  # the commands of the recipe being evaluated, as a user types them
        self.seconds = 0.0  # wall time of the commands run (not cached) so far

    def _call(self, args, out, ok=(0,), out_file=None, out_flag=True):
        """Runs `stresslet ARGS --out OUT` unless OUT holds a finished run of this binary.

        With `out_file`, --out names that file inside the cached directory."""
        # a scene or sweep file a recipe composed (`scratch`) is part of the key by its
        # content: a recipe that changes the file must not get the old file's outputs
        composed = [self.composed[a] for a in args if a in self.composed]
        ident = [self.build, args] + ([composed] if composed else [])
        key = hashlib.sha256(json.dumps(ident).encode()).hexdigest()[:12]
        d = self.cache / f"{out}-{key}"
        # as a user types it: each cached directory by its name, here `out`
        shown = " ".join(shlex.quote(a) for a in args)
        for cached, logical in self.names.items():
            shown = shown.replace(cached, logical)
        self.names[str(d)] = out
        flag = f" --out {out}{'/' + out_file if out_file else ''}" if out_flag else ""
        self.commands.append(f"stresslet {shown}{flag}")
        done = d / ".done"
        inputs = self.inputs(args)
        if done.is_file():
            meta = json.loads(done.read_text())
            # a scene or sweep file of the repository edited since: the outputs are stale (an
            # output cached before inputs were recorded is taken as it is)
            if meta.get("inputs", inputs) == inputs:
                self.last = meta
                return d, self.last
            if not self.quiet:
                print(f"  stale (an input file changed): {self.commands[-1]}", file=sys.stderr, flush=True)
            shutil.rmtree(d)
        d.mkdir(parents=True, exist_ok=True)
        t = time.time()
        if not self.quiet:
            print(f"  running: {self.commands[-1]}", file=sys.stderr, flush=True)
        target = d / out_file if out_file else d
        flags = ["--out", str(target)] if out_flag else []
        p = subprocess.run([str(self.binary), *args, *flags], capture_output=True, text=True)
        wall = time.time() - t
        self.seconds += wall
        if p.returncode not in ok:
            raise EngineError(
                f"`{self.commands[-1]}` exited {p.returncode} (expected {ok}):\n{p.stderr[-2000:]}"
            )
        meta = {"rc": p.returncode, "wall": wall, "stdout": p.stdout, "stderr": p.stderr, "inputs": inputs}
        done.write_text(json.dumps(meta))
        self.last = meta
        return d, meta

    def scratch(self, name, text):
        """Writes `text` to a file of the cache (a scene or sweep file a recipe composes) and
        returns its path; commands show it as NAME."""
        path = self.cache / name
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text)
        self.names[str(path)] = name
        self.composed[str(path)] = hashlib.sha256(text.encode()).hexdigest()
        return path

    def inputs(self, args):
        """The content hashes of the arguments that name files of the repository (a scene or
        sweep file under configs/): the cache key holds their paths, and an edited file must not
        get its old outputs."""
        out = {}
        for a in args:
            f = self.root / a
            if a.startswith("configs/") and f.is_file():
                out[a] = hashlib.sha256(f.read_bytes()).hexdigest()[:16]
        return out

    def run(self, scene, *sets, name=None, force=True, ok=(0, 4, 5, 6), flags=()):
        """`stresslet run SCENE --set K=V ...`; returns (directory, summary.json).

        Blow-up (4), unresolved (5) and stalled (6) stops are results, not failures; an ill-posed stop (3)
        is one where `ok` says so."""
        args = ["run", scene, *flags]
        for s in sets:
            args += ["--set", s]
        if force:
            args.append("--force")
        d, _ = self._call(args, name or scene, ok=ok)
        return d, json.loads((d / "summary.json").read_text())

    def blowup(self, run_dir, *extra, name="blowup"):
        """`stresslet blowup RUN/run.h5 ...`; returns (its directory, blowup.json)."""
        d, _ = self._call(["blowup", str(Path(run_dir) / "run.h5"), *extra], name)
        return d, json.loads((d / "blowup.json").read_text())

    def plot(self, run_dir, *extra, name="plot"):
        """`stresslet plot RUN ...` of one field; returns the PNG's path."""
        d, _ = self._call(["plot", str(run_dir), *extra], name, out_file="plot.png")
        return d / "plot.png"

    def sweep(self, sweep_file, name=None):
        """`stresslet sweep FILE --resume`: a killed regeneration continues the sweep where it
        stopped. Returns (directory, {majority rows, points rows})."""
        import csv

        name = name or Path(sweep_file).stem
        d, _ = self._call(["sweep", sweep_file, "--resume"], name)
        with open(d / "points.csv", newline="") as f:
            points = list(csv.DictReader(f))
        majority = []
        if (d / "majority.csv").exists():
            with open(d / "majority.csv", newline="") as f:
                majority = list(csv.DictReader(f))
        return d, {"points": points, "majority": majority}

    def tool(self, args, name, ok=(0,), out_flag=True):
        """Any other subcommand (`convergence`, `sweep`, `linear`: out_flag=False); returns
        (dir, meta), meta holding its rc, wall time, stdout and stderr."""
        return self._call(list(args), name, ok=ok, out_flag=out_flag)


def command_output(eng, args, env=None, shown=None):
    """The standard output of ARGS run in the workspace (recorded as `shown`, default the
    command itself); an EngineError with its output's tail when it fails."""
    eng.commands.append(shown or " ".join(args))
    p = subprocess.run(args, cwd=eng.root, capture_output=True, text=True, env=env)
    if p.returncode != 0:
        raise EngineError(f"`{' '.join(args)}` failed:\n{p.stdout[-1500:]}{p.stderr[-1500:]}")
    return p


def cargo_output(eng, args, stderr=False):
    """The standard output (and with `stderr`, the standard error after it) of `cargo ARGS`
    in the workspace."""
    cmd = ["cargo", *args]
    eng.commands.append(" ".join(cmd))
    p = subprocess.run(cmd, cwd=eng.root, capture_output=True, text=True)
    if p.returncode != 0:
        raise EngineError(f"`{' '.join(cmd)}` failed:\n{p.stdout[-1500:]}{p.stderr[-1500:]}")
    return p.stdout + (p.stderr if stderr else "")


# The workspace's test build (`cargo test --workspace --release`, what CI runs first) holds
# every test and example with the whole workspace's features: selecting the same packages
# reuses it, where `-p` or a plain `cargo run --example` would rebuild with other features.
WORKSPACE = ["--release", "-q", "--workspace"]


def example_output(eng, name):
    """What the workspace example `name` prints (built with the workspace's test build)."""
    cargo_output(eng, ["build", *WORKSPACE, "--examples"])
    eng.commands[-1] = f"cargo run --release --example {name}"
    exe = eng.root / "target" / "release" / "examples" / name
    p = subprocess.run([str(exe)], cwd=eng.root, capture_output=True, text=True)
    if p.returncode != 0:
        raise EngineError(f"example {name} failed:\n{p.stdout[-1500:]}{p.stderr[-1500:]}")
    return p.stdout


def test_output(eng, target, name):
    """What the test `name` of the test target `target` prints, stdout then stderr."""
    return cargo_output(eng, ["test", *WORKSPACE, "--test", target, "--", "--nocapture", name], stderr=True)


def test_lines(eng, target, name, prefix):
    """The lines the test `name` prints that start with `prefix`."""
    return [l[len(prefix):].strip() for l in test_output(eng, target, name).splitlines() if l.startswith(prefix)]


def branch(eng, scene, *sets, flags=(), name):
    """`stresslet continue SCENE --set K=V ... FLAGS`; returns (directory, branch.csv rows as
    dicts of floats and strings, branch.json)."""
    import csv

    args = ["continue", scene]
    for s in sets:
        args += ["--set", s]
    d, meta = eng.tool([*args, *flags], name)
    with open(d / "branch.csv", newline="") as f:
        rows = []
        for r in csv.DictReader(f):
            row = {}
            for k, v in r.items():
                try:
                    row[k] = float(v) if v not in ("", "true", "false") else {"": None, "true": True, "false": False}[v]
                except ValueError:
                    row[k] = v
            rows.append(row)
    return d, rows, json.loads((d / "branch.json").read_text()), meta["stdout"]
