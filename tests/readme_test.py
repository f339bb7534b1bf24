#!/usr/bin/env python3
"""The READMEs against what they claim.

  readme_test.py commands SOURCE_DIR PROSODY OUT_DIR
      Runs every ```sh block of README.md but the first (the setup commands, which CI runs itself)
      as written, from a scratch layout of the repository (build/prosody, jobs/ and tests/ linked
      in, ../shared beside it), one shell per block, and checks that every file a command names
      with --out, --sheet, --review-sheet, --cues or --events exists afterwards (a sequence's
      first frame). A block after "<!-- readme-test: skip (why) -->" is not run.

  readme_test.py figures SOURCE_DIR PROSODY OUT_DIR
      Every README.md of the tree: each table after "<!-- figures: KEY [N] -->" must have the
      header row of the N-th table (default 1) that KEY's command prints, so a table pasted from a
      command is refreshed by running it again. The commands run here on small inputs: a header
      does not depend on how many clips or characters a run covers.
"""
import os
import re
import shlex
import subprocess
import sys

FENCE = re.compile(r"^```(\w*)\s*$")
SKIP = re.compile(r"^<!-- readme-test: skip \((.+)\) -->$")
MARK = re.compile(r"^<!-- figures: ([a-z-]+)(?: (\d+))? -->$")


def fail(message):
    print(f"readme_test: {message}", file=sys.stderr)
    sys.exit(1)


def sh_blocks(readme):
    """(first line number, text) of every ```sh block, the skipped ones left out."""
    lines = open(readme, encoding="utf-8").read().split("\n")
    blocks, i, skip = [], 0, None
    while i < len(lines):
        m = SKIP.match(lines[i])
        if m:
            skip = m.group(1)
        f = FENCE.match(lines[i])
        if f:
            start = i + 1
            i += 1
            while i < len(lines) and not lines[i].startswith("```"):
                i += 1
            if f.group(1) == "sh" and skip is None:
                blocks.append((start + 1, "\n".join(lines[start:i])))
            skip = None
        i += 1
    return blocks


def named_outputs(command):
    out = []
    words = shlex.split(command, comments=True)
    for k, w in enumerate(words[:-1]):
        if w in ("--out", "--sheet", "--review-sheet", "--cues", "--events", "--out-dir"):
            out.append(re.sub(r"%0?(\d*)d", lambda m: "0" * int(m.group(1) or 1), words[k + 1]))
    return out


def run_commands(source, prosody, out):
    blocks = sh_blocks(os.path.join(source, "README.md"))
    if len(blocks) < 2:
        fail("README.md: expected the setup block and at least one recipe")
    repo = os.path.join(out, "repo")
    subprocess.run(["rm", "-rf", out], check=True)
    os.makedirs(os.path.join(repo, "build"))
    os.symlink(os.path.realpath(os.path.join(source, "..", "shared")), os.path.join(out, "shared"))
    for name in ("jobs", "tests"):
        os.symlink(os.path.join(source, name), os.path.join(repo, name))
    # The launcher and the engine beside it, as the build leaves them.
    for name in ("prosody", "prosody-engine", "libprosody_imaging.so"):
        os.symlink(os.path.join(os.path.dirname(prosody), name), os.path.join(repo, "build", name))
    for line, text in blocks[1:]:
        print(f"README.md:{line}:\n{text}", flush=True)
        r = subprocess.run(["sh", "-e", "-c", text], cwd=repo, capture_output=True, text=True)
        if r.returncode != 0:
            fail(f"README.md:{line}: exit {r.returncode}\n{r.stdout[-2000:]}{r.stderr[-2000:]}")
        for command in text.split("\n"):
            for path in named_outputs(command):
                if not os.path.exists(os.path.join(repo, path)):
                    fail(f"README.md:{line}: {path} was not written by: {command}")
    print(f"{len(blocks) - 1} README blocks ran as written")


def tables(text):
    """The header rows of the Markdown tables in text, in order."""
    headers, previous = [], ""
    for line in text.split("\n"):
        if line.startswith("|") and not previous.startswith("|"):
            headers.append(line.strip())
        previous = line
    return headers


def figure_commands(source, prosody, out):
    shared = os.path.realpath(os.path.join(source, "..", "shared", "data"))
    clip = os.path.join(shared, "audio", "cmu_arctic_aew_a0002_male_en.wav")
    grid = os.path.join(shared, "video", "grid")
    review = os.path.join(out, "review")
    job = os.path.join(source, "jobs", "examples", "grid_review.json")
    return {
        "bench": [[prosody, "bench", "--markdown", "--seconds", "0.5", "--sizes", "64x36"]],
        "motion-report": [[prosody, "motion-report", clip]],
        "lipsync-report": [[prosody, "lipsync-report", clip, "--grid", os.path.join(grid, "grid_id2_vcd_swwp2s.mpg"),
                            os.path.join(grid, "grid_swwp2s.align")]],
        "review": [[prosody, "-q", "bake", job, "--only", "grid_swwp2s", "--out-dir", review],
                   [prosody, "report", job, "--out-dir", review, "--markdown"]],
    }


def check_figures(source, prosody, out):
    subprocess.run(["rm", "-rf", out], check=True)
    os.makedirs(out)
    commands = figure_commands(source, prosody, out)
    printed = {}
    checked = 0
    for root, dirs, files in os.walk(source):
        dirs[:] = [d for d in dirs if not d.startswith((".", "build"))]
        if "README.md" not in files:
            continue
        readme = os.path.join(root, "README.md")
        lines = open(readme, encoding="utf-8").read().split("\n")
        for i, line in enumerate(lines):
            m = MARK.match(line)
            if not m:
                continue
            key, n = m.group(1), int(m.group(2) or 1)
            where = f"{os.path.relpath(readme, source)}:{i + 1}"
            if key not in commands:
                fail(f"{where}: no command is known for figures '{key}'")
            if key not in printed:
                text = ""
                for c in commands[key]:
                    r = subprocess.run(c, capture_output=True, text=True)
                    if r.returncode != 0:
                        fail(f"{where}: {' '.join(c)}: exit {r.returncode}\n{r.stderr[-2000:]}")
                    text = r.stdout
                printed[key] = tables(text)
            header = lines[i + 1].strip() if i + 1 < len(lines) else ""
            if len(printed[key]) < n:
                fail(f"{where}: '{key}' printed {len(printed[key])} tables, the README shows table {n}")
            if header != printed[key][n - 1]:
                fail(f"{where}: the table's header differs from what '{key}' prints now; run it again and paste:\n"
                     f"  README:  {header}\n  command: {printed[key][n - 1]}")
            checked += 1
    if checked == 0:
        fail("no <!-- figures: ... --> table found in any README.md")
    print(f"{checked} tables match their commands ({', '.join(sorted(printed))})")


if __name__ == "__main__":
    if len(sys.argv) != 5 or sys.argv[1] not in ("commands", "figures"):
        fail("usage: readme_test.py commands|figures SOURCE_DIR PROSODY OUT_DIR")
    mode, source, prosody, out = sys.argv[1], os.path.realpath(sys.argv[2]), os.path.realpath(sys.argv[3]), os.path.realpath(sys.argv[4])
    (run_commands if mode == "commands" else check_figures)(source, prosody, out)
