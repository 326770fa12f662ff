#!/usr/bin/env python3
"""Picks a small seed corpus (default 40 files) out of a grown libFuzzer corpus: a greedy set
cover of libFuzzer's features, using the per-file FT lines of a merge control file written with
-set_cover_merge=1 (which lists every feature of every file, not only the new ones).

  cd fuzz
  RUSTC_BOOTSTRAP=1 cargo fuzz build fmi2_calls          # or fmi3_calls
  target/x86_64-unknown-linux-gnu/release/fmi2_calls -set_cover_merge=1 -merge_control_file=/tmp/mcf \
      /tmp/empty-dir target/corpus-work/fmi2_calls corpus/fmi2_calls
  python3 seeds/select_corpus.py /tmp/mcf corpus/fmi2_calls 40

Hand-made seeds (corpus/<target>/seed-*, from make_seeds.py and make_fmi3_seeds.py) and the
reproducers of fixed defects (repro-*) are always kept; the rest of the target directory is
replaced by the picked files, named by their SHA-1 like libFuzzer's."""
import hashlib, os, sys

control, target = sys.argv[1], sys.argv[2]
budget = int(sys.argv[3]) if len(sys.argv) > 3 else 40
lines = open(control).read().splitlines()
nfiles = int(lines[0])
files = lines[2:2 + nfiles]
cov = {}
for line in lines[2 + nfiles:]:
    parts = line.split()
    if parts and parts[0] == "FT":
        cov[int(parts[1])] = set(parts[2:])

size = {i: os.path.getsize(f) for i, f in enumerate(files) if os.path.exists(f)}
cov = {i: c for i, c in cov.items() if i in size}
KEPT = ("seed-", "repro-")
keep = [i for i, f in enumerate(files) if os.path.basename(f).startswith(KEPT)
        and os.path.dirname(os.path.abspath(f)) == os.path.abspath(target)]
covered = set().union(*(cov.get(i, set()) for i in keep)) if keep else set()
total = set().union(*cov.values())
picked = []
while len(picked) < budget:
    best, gain = None, 0
    for i, c in cov.items():
        g = len(c - covered)
        if g > gain or (g == gain and g > 0 and size[i] < size[best]):
            best, gain = i, g
    if best is None:
        break
    picked.append(best)
    covered |= cov[best]
print(f"{len(keep)} hand seeds + {len(picked)} picked cover {len(covered)} of {len(total)} features")

data = [open(files[i], "rb").read() for i in picked]
for name in os.listdir(target):
    if not name.startswith(KEPT):
        os.remove(os.path.join(target, name))
for d in data:
    with open(os.path.join(target, hashlib.sha1(d).hexdigest()), "wb") as f:
        f.write(d)
