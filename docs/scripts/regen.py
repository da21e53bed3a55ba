#!/usr/bin/env python3
"""Regenerate, or check, every generated number, table and picture of docs/ and the README.

    python3 docs/scripts/regen.py write            # rerun everything, rewrite the pages
    python3 docs/scripts/regen.py check --fast     # the CI subset: fail on a moved number
    python3 docs/scripts/regen.py check            # everything
    python3 docs/scripts/regen.py selftest         # the check must catch a changed number
    python3 docs/scripts/regen.py check --fast --selftest   # both, from one evaluation (CI)
    python3 docs/scripts/regen.py list             # recipes, and the numbers not generated
    python3 docs/scripts/regen.py show --only X    # print the texts of recipes X

Options: --bin PATH (default target/release/stresslet), --only NAME (recipes whose name
starts with NAME, e.g. blowup or blowup.s1_modes), --cache DIR (default out/docs: engine
outputs, reused for the same binary and arguments). Exit status 1 when a check fails.
Stdlib only; the spans' syntax and the comparison rule are in docsgen/.
"""

import argparse
import json
import shutil
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from docsgen import markers, values  # noqa: E402
from docsgen.engine import Engine, EngineError  # noqa: E402
from docsgen.recipes import RECIPES, Output  # noqa: E402
import docsgen.pages  # noqa: E402,F401  (registers the recipes)

ROOT = Path(__file__).resolve().parents[2]
NUMBERS = "docs/numbers.json"


def selected(args):
    out = [r for r in RECIPES if (not args.fast or r.fast) and (not args.only or r.name.startswith(args.only))
           and (not r.hours or args.all or (args.only and r.name == args.only))]
    if not out:
        raise SystemExit(f"no recipe matches --only {args.only!r}{' among the fast ones' if args.fast else ''}")
    return out


def evaluate(recipes, eng):
    """Runs each recipe; returns {key: (encoded text, recipe)}."""
    texts = {}
    for r in recipes:
        t0 = time.time()
        eng.commands = []
        r.keys.clear()
        r.images.clear()
        r.func(eng, Output(r))
        r.commands = list(dict.fromkeys(eng.commands))
        r.seconds = time.time() - t0
        print(f"{r.name}: {len(r.keys)} keys, {len(r.images)} pictures, {r.seconds:.1f} s", file=sys.stderr)
        for k, v in r.keys.items():
            if k in texts:
                raise SystemExit(f"key {k!r} is made by both {texts[k][1].name} and {r.name}")
            texts[k] = (v, r)
    return texts


def check(root, texts, complete, skipped_prefixes=()):
    """The differences between the pages under `root` and `texts`, as lines. With `complete`,
    a span no recipe made is one, unless its key starts with one of `skipped_prefixes` (the
    keys of the recipes not run)."""
    documented = markers.scan(root)
    bad = []
    for key, (enc, r) in sorted(texts.items()):
        if key not in documented:
            bad.append(f"{key} ({r.name}): no span <!-- gen:{key} --> in the pages")
            continue
        page, doc = documented[key]
        text, raws = values.decode(enc)
        why = values.compare(doc, text, raws)
        if why:
            rel = Path(page).relative_to(root)
            bad.append(f"{rel}: {key} ({r.name}): {why}\n    documented: {doc!r}\n    engine now: {text!r}")
    if complete:
        for key, (page, _) in sorted(documented.items()):
            if key not in texts and not key.startswith(tuple(skipped_prefixes)):
                bad.append(f"{Path(page).relative_to(root)}: {key}: no recipe makes it")
    return bad


def write(root, texts, recipes):
    plain = {k: values.decode(v)[0] for k, (v, _) in texts.items()}
    documented = markers.scan(root)
    missing = sorted(set(plain) - set(documented))
    if missing:
        raise SystemExit("no span in the pages for: " + ", ".join(missing))
    for page in markers.rewrite(root, plain):
        print(f"wrote {page.relative_to(root)}", file=sys.stderr)
    for r in recipes:
        for src, target in r.images:
            dst = root / "docs" / target
            if not dst.exists() or dst.read_bytes() != Path(src).read_bytes():
                shutil.copyfile(src, dst)
                print(f"wrote docs/{target}", file=sys.stderr)
    # the provenance of every key: its page, its text and the commands behind it
    path = root / NUMBERS
    record = json.loads(path.read_text()) if path.exists() else {}
    for k, (enc, r) in texts.items():
        record[k] = {
            "page": str(Path(documented[k][0]).relative_to(root)),
            "recipe": r.name,
            "text": plain[k],
            "timing": values.has_timing(values.decode(enc)[1]),
            "commands": r.commands,
        }
    # a key no page has any more (a partial write keeps the others' records)
    record = {k: v for k, v in record.items()
              if k in documented or (k.startswith("img/") and (root / "docs" / k).exists())}
    for r in recipes:
        for _, target in r.images:
            record[f"img/{Path(target).name}"] = {"page": "docs/" + target, "recipe": r.name, "commands": r.commands}
    path.write_text(json.dumps(dict(sorted(record.items())), indent=1, ensure_ascii=False) + "\n")


def coverage(root):
    """Per page: the generated spans and the numbers printed outside them (prose and code)."""
    for page in markers.pages(root):
        text = page.read_text()
        spans = markers.spans(text)
        rest = markers.SPAN.sub("", text)
        rest = "\n".join(l for l in rest.splitlines() if not l.lstrip().startswith(("```", "stresslet ", "#")))
        print(f"{page.relative_to(root)}: {len(spans)} spans, {len(values.NUMBER.findall(rest))} numbers outside them")


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("command", choices=["write", "check", "selftest", "list", "show"])
    ap.add_argument("--fast", action="store_true", help="only the CI subset of recipes")
    ap.add_argument("--only", help="only recipes whose name starts with this")
    ap.add_argument("--selftest", action="store_true", help="check: then run the selftest on the same values")
    ap.add_argument("--all", action="store_true", help="also the recipes that take hours (named by `list`)")
    ap.add_argument("--bin", default=str(ROOT / "target/release/stresslet"))
    ap.add_argument("--cache", default=str(ROOT / "out/docs"))
    args = ap.parse_args()
    if args.command == "list":
        for r in RECIPES:
            print(f"{r.name}{'  (fast)' if r.fast else ''}{'  (hours: --all)' if r.hours else ''}")
        coverage(ROOT)
        return 0
    recipes = selected(args)
    complete = not args.fast and not args.only
    skipped = [r for r in RECIPES if r.hours and r not in recipes]
    if complete and skipped:
        print("not run (hours of CPU; --all runs them): " + ", ".join(r.name for r in skipped), file=sys.stderr)
    t0 = time.time()
    try:
        eng = Engine(args.bin, args.cache)
        texts = evaluate(recipes, eng)
    except EngineError as e:
        print(f"regen: {e}", file=sys.stderr)
        return 2
    print(f"{len(texts)} keys from {len(recipes)} recipes in {time.time() - t0:.1f} s "
          f"({eng.seconds:.1f} s of engine runs not cached)", file=sys.stderr)
    if args.command == "write":
        write(ROOT, texts, recipes)
        return 0
    if args.command == "show":
        for k, (v, r) in texts.items():
            print(f"--- {k} ({r.name})\n{values.decode(v)[0]}")
        return 0
    if args.command == "check":
        bad = check(ROOT, texts, complete, [k for r in skipped for k in getattr(r.func, "keys", ())])
        for line in bad:
            print(line)
        print(f"check: {len(texts) - len(bad)} of {len(texts)} keys as documented", file=sys.stderr)
        if bad or not args.selftest:
            return 1 if bad else 0
    return selftest(texts)


def selftest(texts):
    """A copy of the pages with one documented number changed must fail the check, naming
    that key, and the unchanged copy must pass."""
    import math

    # (key, index of a number the engine computed: not a literal, not a timing)
    numeric = [(k, i) for k, (v, _) in sorted(texts.items())
               for i, r in enumerate(values.decode(v)[1][:1]) if r is not None and not math.isnan(r)]
    if not numeric:
        raise SystemExit("selftest: no generated number to change")
    with tempfile.TemporaryDirectory() as tmp:
        copy = Path(tmp)
        for page in markers.pages(ROOT):
            (copy / page.relative_to(ROOT)).parent.mkdir(parents=True, exist_ok=True)
            shutil.copyfile(page, copy / page.relative_to(ROOT))
        if check(copy, texts, False):
            print("selftest: the unchanged pages fail the check (run `regen.py check`)")
            return 1
        key, index = numeric[len(numeric) // 2]
        documented = markers.scan(copy)
        page, doc = documented[key]
        m = list(values.NUMBER.finditer(doc))[index]
        tok = m.group(0)
        moved = values.parse(tok) + 3 * values.unit(tok)
        decimals = len(tok.split(".")[1].lower().split("e")[0]) if "." in tok else 0
        new_tok = f"{moved:.{decimals}f}" if "e" not in tok.lower() else f"{moved:.{decimals}e}"
        changed = doc[: m.start()] + new_tok + doc[m.end():]
        markers.rewrite(copy, {key: changed})
        bad = check(copy, texts, False)
        if len(bad) != 1 or key not in bad[0]:
            print(f"selftest: changing {key}'s {tok} to {new_tok} was not caught: {bad}")
            return 1
        print(f"selftest: changing {key}'s {tok} to {new_tok} in {Path(page).relative_to(copy)} fails the check:\n  {bad[0]}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
