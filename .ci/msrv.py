"""Checks the declared MSRV without a second toolchain (none can be installed here).

The workspace declares `rust-version`; clippy's `incompatible_msrv` lint (run with -D warnings by
.ci/run) rejects std APIs newer than it in our code. This script checks the other half: every
package in the locked dependency graph declares a rust-version no newer than ours (or none), so
`cargo build --locked` with that toolchain resolves the same graph. Usage: cargo metadata
--format-version 1 --locked | python3 .ci/msrv.py
"""
import json
import sys


def version(text):
    return tuple(int(x) for x in text.split("."))[:3] + (0,) * (3 - len(text.split(".")))


def main():
    meta = json.load(sys.stdin)
    members = set(meta["workspace_members"])
    ours = {p["rust_version"] for p in meta["packages"] if p["id"] in members}
    if len(ours) != 1 or None in ours:
        print(f"msrv: workspace members must share one rust-version, found {sorted(map(str, ours))}")
        return 1
    msrv = ours.pop()
    resolved = {n["id"] for n in meta["resolve"]["nodes"]}
    bad = []
    for p in meta["packages"]:
        if p["id"] not in resolved or p["id"] in members or not p.get("rust_version"):
            continue
        if version(p["rust_version"]) > version(msrv):
            bad.append(f"{p['name']} {p['version']} needs rust {p['rust_version']}")
    if bad:
        print(f"msrv {msrv}: dependencies that need a newer toolchain:\n  " + "\n  ".join(bad))
        return 1
    print(f"msrv {msrv}: {len(resolved) - len(members)} locked dependencies declare no newer rust-version")
    return 0


if __name__ == "__main__":
    sys.exit(main())
