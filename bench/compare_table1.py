"""
Table I's rows planned by two checkouts of the package in the same run, interleaved.

    .venv/bin/python bench/compare_table1.py OTHER_REPO [--rounds N] [--json FILE]

Starts one worker process per checkout (this one and ``OTHER_REPO``, e.g. a clone of main;
each imports the package and bench/table1.py of its own tree through PYTHONPATH) and asks them
in turn to plan each row of bench/table1.py once per round, alternating which goes first, so
both see the same load of a shared machine.  The 6-D A* row (a 15 minute timeout) is left out.
Prints per row the median seconds of both, their ratio (this / other) and the chart counts,
and writes every run to JSON.
"""

from __future__ import annotations

import argparse
import json
import os
from pathlib import Path
import statistics
import subprocess
import sys

HERE = Path(__file__).resolve().parents[1]
#: what each worker runs: plan the rows it is sent ("row strategy" lines), answer with JSON
WORKER = """
import json, sys
sys.path.insert(0, sys.argv[1] + '/bench')
import table1
print(json.dumps({'ready': table1.__file__}), flush=True)
for line in sys.stdin:
    row, strategy = line.split()
    print(json.dumps(table1.run_row(table1.ROWS[int(row) - 1], strategy, 300.0)), flush=True)
"""


def _worker(repo: Path) -> subprocess.Popen:
    env = dict(os.environ, PYTHONPATH=str(repo))
    proc = subprocess.Popen([sys.executable, '-c', WORKER, str(repo)], stdin=subprocess.PIPE,
                            stdout=subprocess.PIPE, text=True, env=env, cwd='/')
    ready = json.loads(proc.stdout.readline())
    if not ready['ready'].startswith(str(repo)):
        raise SystemExit(f'{repo}: the worker imported {ready["ready"]}')
    return proc


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.strip().splitlines()[0])
    parser.add_argument('other', type=Path, help='the other checkout (its repository root)')
    parser.add_argument('--rounds', type=int, default=5)
    parser.add_argument('--json', type=Path, default=Path('bench/compare_table1.json'))
    args = parser.parse_args(argv)
    sides = {'this': HERE, 'other': args.other.resolve()}
    workers = {name: _worker(repo) for name, repo in sides.items()}
    jobs = [(row, s) for row in range(1, 8) for s in ('gbf', 'astar')
            if not (row == 7 and s == 'astar')]
    runs: dict = {(row, s, side): [] for row, s in jobs for side in sides}
    for k in range(args.rounds):
        for row, s in jobs:
            order = ['this', 'other'] if (k + row) % 2 else ['other', 'this']
            for side in order:
                workers[side].stdin.write(f'{row} {s}\n')
                workers[side].stdin.flush()
                runs[(row, s, side)].append(json.loads(workers[side].stdout.readline()))
    for proc in workers.values():
        proc.stdin.close()
        proc.wait()
    table = []
    for row, s in jobs:
        this, other = runs[(row, s, 'this')], runs[(row, s, 'other')]
        median = {n: statistics.median(r['seconds'] for r in v)
                  for n, v in (('this', this), ('other', other))}
        entry = {'row': row, 'strategy': s, 'robot': this[0]['robot'], 'query': this[0]['query'],
                 'variant': this[0]['variant'], 'seconds_this': median['this'],
                 'seconds_other': median['other'], 'ratio': median['this'] / median['other'],
                 'runs_this': this, 'runs_other': other}
        table.append(entry)
        print(f"{row} {s:5} {entry['robot']:13} {entry['query']:20} other "
              f"{median['other']:7.3f} s ({other[0]['charts']:4} charts, {other[0]['status']}) "
              f"this {median['this']:7.3f} s ({this[0]['charts']:4} charts, {this[0]['status']}) "
              f"ratio {entry['ratio']:.2f}", flush=True)
    args.json.parent.mkdir(parents=True, exist_ok=True)
    args.json.write_text(json.dumps({'other': str(sides['other']), 'rounds': args.rounds,
                                     'rows': table}, indent=1))
    print(f'wrote {args.json}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
