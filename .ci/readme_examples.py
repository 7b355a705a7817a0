"""Builds each library README's first example as a stranger would: copied unchanged into a
`main.rs` of a new crate outside the workspace that depends on the library by path and has
nalgebra 0.35 of its own (a newer nalgebra than the libraries use). Usage, from the repository
root: python3 .ci/readme_examples.py [TARGET_DIR [CRATE ...]] (all four libraries by default)
"""
import os
import pathlib
import re
import subprocess
import sys
import tempfile

ROOT = pathlib.Path(__file__).resolve().parent.parent
CRATES = {"dmps": "dmp", "glis": "glisp", "ergo-metrics": "ergo-metrics", "ur-rtde": "ur-rtde"}


def first_example(readme):
    m = re.search(r"```rust[^\n]*\n(.*?)```", readme.read_text(), re.S)
    if not m:
        raise SystemExit(f"{readme}: no ```rust example")
    code = m.group(1)
    hidden = [l for l in code.splitlines() if l.lstrip().startswith("# ") or l.strip() == "#"]
    if hidden:
        raise SystemExit(f"{readme}: the first example has hidden doctest lines, so it does not "
                         f"copy-paste: {hidden[0]!r}")
    if "fn main" not in code:
        raise SystemExit(f"{readme}: the first example has no fn main, so it does not copy-paste")
    return code


def main():
    target = sys.argv[1] if len(sys.argv) > 1 else str(ROOT / "target")
    only = sys.argv[2:]
    crates = {n: f for n, f in CRATES.items() if not only or n in only}
    with tempfile.TemporaryDirectory() as tmp:
        user = pathlib.Path(tmp) / "user"
        (user / "src" / "bin").mkdir(parents=True)
        deps = "\n".join(f'{name} = {{ path = "{ROOT / folder}" }}' for name, folder in crates.items())
        (user / "Cargo.toml").write_text(f"""[package]
name = "readme-user"
version = "0.0.0"
edition = "2021"
publish = false

[dependencies]
{deps}
nalgebra = "0.35"

[workspace]
""")
        # A user's own code with its own nalgebra, beside the README example.
        (user / "src" / "lib.rs").write_text("pub fn own() -> nalgebra::Vector3<f64> { nalgebra::Vector3::x() }\n")
        for name, folder in crates.items():
            code = first_example(ROOT / folder / "README.md")
            (user / "src" / "bin" / f"{name}.rs").write_text(code)
        env = dict(os.environ, CARGO_TARGET_DIR=target)
        r = subprocess.run(["cargo", "build", "--quiet", "--bins"], cwd=user, env=env)
        if r.returncode != 0:
            print("readme examples: a README's first example does not compile in a user crate")
            return 1
        tree = subprocess.run(["cargo", "tree", "-i", "nalgebra@0.35", "--depth", "0"], cwd=user,
                              env=env, capture_output=True, text=True)
        print(tree.stdout.strip())
        print(f"readme examples: {len(crates)} first example(s) compile unchanged beside nalgebra 0.35")
    return 0


if __name__ == "__main__":
    sys.exit(main())
