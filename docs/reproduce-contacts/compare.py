"""Write README.md's table: ``swarm-env reproduce --set contacts=solid`` against contacts=none.

python docs/reproduce-contacts/compare.py NONE/results.json SOLID/results.json OUT_DIR
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

KEYS = (
    "inside_fraction_tail",
    "collisions",
    "contact_time",
    "max_robot_penetration",
    "collided_fraction",
    "obstacle_contacts",
)


def _mean(row: dict, key: str, seeds: set) -> float | None:
    vals = [r.get(key) for r in row["per_seed"] if r["seed"] in seeds and r.get(key) is not None]
    return sum(vals) / len(vals) if vals else None


def main(before_path: str, solid_path: str, out_dir: str) -> None:
    before, solid = json.loads(Path(before_path).read_text()), json.loads(Path(solid_path).read_text())
    seeds = {r["seed"] for row in solid["rows"] for r in row["per_seed"]}
    lines = [
        "# `swarm-env reproduce` with solid robot bodies",
        "",
        f"Solid: `{solid['command']}` ({solid['runtime_s']} s).",
        f"None (the paper's point masses): `{before['command']}`, its seeds {sorted(seeds)} only.",
        "",
        "| case | variant | contacts | " + " | ".join(KEYS) + " | extra |",
        "|---" * (len(KEYS) + 4) + "|",
    ]
    old_rows = {(r["case"], r["variant"]): r for r in before["rows"]}
    for row in solid["rows"]:
        for label, r in (("none", old_rows.get((row["case"], row["variant"]))), ("solid", row)):
            if r is None:
                continue
            cells = ["n/a" if (v := _mean(r, k, seeds)) is None else f"{v:.3g}" for k in KEYS]
            lines.append(
                f"| {row['case']} | {row['variant']} | {label} | "
                + " | ".join(cells)
                + f" | {r.get('extra_text', '')} |"
            )
    lines += [
        "",
        "contact_time etc. for `none` are measured on the same bodies (radius 0.5 m) without the contact response.",
    ]
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    (out / "table.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main(*sys.argv[1:4])
