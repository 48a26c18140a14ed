#!/usr/bin/env python3
"""Runs every `$ vantage ...` command shown in README.md and docs/*.md, from the repository's
root, and compares what it prints (stdout and stderr) with the lines the page shows after it.
A line `...` (indented or not) in the page stands for any lines."""
import pathlib
import shlex
import subprocess
import sys

vantage, root = sys.argv[1], pathlib.Path(sys.argv[2])
pages = [root / "README.md"] + sorted((root / "docs").glob("*.md")) + sorted((root / "plugins").glob("*/README.md"))
failures, commands = 0, 0


def matches(expected, actual):
    """Whether actual holds the expected lines in order, `...` standing for any lines."""
    if not expected:
        return not actual
    if expected[0].strip() == "...":
        return any(matches(expected[1:], actual[i:]) for i in range(len(actual) + 1))
    return bool(actual) and actual[0] == expected[0] and matches(expected[1:], actual[1:])


def examples_of(block):
    """The commands of a block, each with its line and the lines shown after it."""
    out = []
    for text, at in block:
        if text.startswith("$ vantage "):
            out.append((text[2:], at, []))
        elif out:
            out[-1][2].append(text)
    return out


for page in pages:
    inside, block = False, []
    for number, line in enumerate(page.read_text().splitlines(), 1):
        if not line.startswith("```"):
            if inside:
                block.append((line, number))
            continue
        if inside:
            for command, at, expected in examples_of(block):
                commands += 1
                argv = shlex.split(command)
                argv[0] = vantage
                result = subprocess.run(argv, cwd=root, capture_output=True, text=True, timeout=120)
                actual = (result.stdout + result.stderr).splitlines()
                if not matches(expected, actual):
                    failures += 1
                    print(f"FAIL {page.relative_to(root)}:{at}: {command}\n  expected:\n    "
                          + "\n    ".join(expected) + "\n  got:\n    " + "\n    ".join(actual))
        inside, block = not inside, []

print(f"docs commands: {commands} run, {failures} differ")
sys.exit(1 if failures or commands == 0 else 0)
