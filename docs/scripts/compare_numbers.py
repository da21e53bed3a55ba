#!/usr/bin/env python3
"""Compare a checkout's regenerated docs with its commit (docs/reproducing.md, "Regenerated on
a fresh clone"): for every key of docs/numbers.json that the named recipes wrote, whether its
text and commands are the commit's, or differ in a key marked as a timing, or differ otherwise;
and every picture byte for byte.

    python3 docs/scripts/compare_numbers.py CHECKOUT [RECIPE_PREFIX ...]

Run it in (or name) a clone after `regen.py write`; without prefixes every key counts. Exit
status 1 when a key that is not a timing differs. Stdlib only.
"""
import json
import os
import subprocess
import sys


def main(argv):
    if not argv or argv[0] in ("-h", "--help"):
        print(__doc__.strip())
        return 0 if argv else 2
    repo, prefixes = argv[0], argv[1:]
    git = ["git", "-C", repo]
    old = json.loads(subprocess.check_output(git + ["show", "HEAD:docs/numbers.json"]))
    with open(os.path.join(repo, "docs", "numbers.json"), encoding="utf-8") as f:
        new = json.load(f)
    counts = dict.fromkeys(["same", "timing moved", "DIFFERS", "picture same", "picture moved"], 0)
    for key, entry in sorted(new.items()):
        if prefixes and not any(entry["recipe"].startswith(p) for p in prefixes):
            continue
        before = old.get(key, {})
        if "text" in entry:
            if before.get("text") == entry["text"] and before.get("commands") == entry["commands"]:
                counts["same"] += 1
            elif entry.get("timing"):
                counts["timing moved"] += 1
            else:
                counts["DIFFERS"] += 1
                print(f"DIFFERS {key}\n  commit: {before.get('text')}\n  now:    {entry['text']}")
        else:
            same = subprocess.run(git + ["diff", "--quiet", "HEAD", "--", "docs/" + key]).returncode == 0
            counts["picture same" if same else "picture moved"] += 1
            if not same:
                print(f"picture moved {key} ({entry['recipe']})")
    print(", ".join(f"{k}: {v}" for k, v in counts.items()))
    return 1 if counts["DIFFERS"] else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
