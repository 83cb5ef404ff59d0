"""Build the HTML template that lets ``dvc plots show`` render offline.

DVC's page loads vega, vega-lite and vega-embed from a CDN (dvc-render's ``VegaRenderer.SCRIPTS``),
so without internet its data plots stay blank. This writes ``vendor/vega/dvc_plots_template.html``
with the three libraries inlined; ``.dvc/config`` names it (``plots.html_template``), so every
``dvc plots show`` and ``dvc exp show``'s plots use it. The template has no ``{scripts}``
placeholder, which is where DVC would put its CDN tags.

The libraries are the npm registry's packages, at the versions dvc-render names (the specs DVC
writes are made for them), fetched with ``npm pack`` and checked against the integrity hashes
pinned below. All three are BSD-3-Clause; their licence texts go into the template and beside it.

The template (about 0.8 MB) is committed: ``dvc plots show`` must work on a machine with no
network and no npm, which a rebuild during set-up could not promise. Rebuild it after changing
a pin (e.g. when an upgraded dvc-render names other versions; tests/test_plots_template.py says so):

    python scripts/build_plots_template.py           # needs npm and the registry
    python scripts/build_plots_template.py --check   # exit 1 if the committed template differs
"""

from __future__ import annotations

import argparse
import base64
import hashlib
import io
import json
import subprocess
import sys
import tarfile
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
OUT = ROOT / "vendor" / "vega"
TEMPLATE = OUT / "dvc_plots_template.html"
MANIFEST = OUT / "manifest.json"

#: (npm package, version, file inlined, npm integrity of the package tarball)
PACKAGES = (
    ("vega", "5.20.2", "build/vega.min.js",
     "sha512-qmH7aD9GGPpssVdxL1xgcdxTbQzyRUeRR16Os385ymvQhiwCYQNA6+eXUPAZDTVLfk0RXu6Jzj6kUE5jQ80EVw=="),
    ("vega-lite", "5.2.0", "build/vega-lite.min.js",
     "sha512-Yxcg8MvYfxHcG6BbkaKT0oVCIMIcE19UvqIsEwBmyd/7h2nzW7oRnID81T8UrY7hpDrIr6wa2JADOT2dhGNErw=="),
    ("vega-embed", "6.18.2", "build/vega-embed.min.js",
     "sha512-wcDyQPE4J5aiCDc3/suH5RQDvrKkjuLkhzUcbOLwEkNF8/+pp17tS0JghzEvAPNRg+5aG1/N2ydixq8Lk3dOlg=="),
)
#: dvc-render's placeholders: DVC replaces each literally, so none may occur inside the libraries
PLACEHOLDERS = ("{scripts}", "{plot_divs}", "{refresh_tag}")

PAGE = """<!DOCTYPE html>
<html lang="en">
<head>
<meta charset="utf-8">
<meta name="viewport" content="width=device-width, initial-scale=1">
{refresh_tag}
<title>DVC Plots (offline)</title>
<!-- Made by scripts/build_plots_template.py: %(sources)s, inlined from the npm registry's
     packages, so that the page needs no network. Their licences are at the end of this page. -->
%(scripts)s
<style>
body{font-family:system-ui,sans-serif;margin:12px}
table{border-spacing:15px}
img{max-width:100%%;height:auto}
</style>
</head>
<body>
{plot_divs}
<template id="third-party-licences">
%(licences)s
</template>
</body>
</html>
"""


def integrity(data: bytes) -> str:
    """npm's integrity string of a tarball: ``sha512-`` and the base64 digest."""
    return "sha512-" + base64.b64encode(hashlib.sha512(data).digest()).decode("ascii")


def fetch(name: str, version: str, expected: str, workdir: Path) -> bytes:
    """The package tarball through ``npm pack``, refused unless its hash is the pinned one."""
    run = subprocess.run(["npm", "pack", f"{name}@{version}", "--json", "--pack-destination", str(workdir)],
                         capture_output=True, text=True, cwd=workdir)
    if run.returncode != 0:
        raise SystemExit(f"npm pack {name}@{version} failed: {run.stderr.strip()[-500:]}")
    filename = json.loads(run.stdout)[0]["filename"]
    data = (workdir / filename).read_bytes()
    if integrity(data) != expected:
        raise SystemExit(f"{name}@{version}: the registry's tarball is {integrity(data)}, pinned {expected}")
    return data


def _member(tar: tarfile.TarFile, path: str) -> str:
    return tar.extractfile(f"package/{path}").read().decode("utf-8")


def build(tarballs: dict[str, bytes]) -> tuple[str, dict]:
    """The template's text and its manifest from the packages' tarballs."""
    scripts, licences, manifest = [], [], {"packages": []}
    for name, version, path, pinned in PACKAGES:
        with tarfile.open(fileobj=io.BytesIO(tarballs[name]), mode="r:gz") as tar:
            code, licence = _member(tar, path), _member(tar, "LICENSE")
            meta = json.loads(_member(tar, "package.json"))
        if meta["version"] != version:
            raise SystemExit(f"{name}: the tarball says version {meta['version']}, pinned {version}")
        found = [p for p in PLACEHOLDERS if p in code]
        if found:
            raise SystemExit(f"{name}@{version} holds {found}, which DVC would replace inside the code")
        code = code.replace("</script", "<\\/script")  # inside a script element the text must not close it
        scripts.append(f'<script data-package="{name}@{version}">\n{code}\n</script>')
        licences.append(f"<pre data-package=\"{name}@{version}\">{name} {version} ({meta['license']})\n\n"
                        f"{licence.replace('&', '&amp;').replace('<', '&lt;')}</pre>")
        manifest["packages"].append({
            "name": name, "version": version, "file": path, "license": meta["license"],
            "source": f"npm registry, {name}@{version} (npm pack)", "integrity": pinned,
            "sha256_of_file": hashlib.sha256(code.encode("utf-8")).hexdigest(),
        })
    sources = ", ".join(f"{n} {v}" for n, v, _, _ in PACKAGES)
    page = PAGE % {"sources": sources, "scripts": "\n".join(scripts), "licences": "\n".join(licences)}
    return page, manifest


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--check", action="store_true", help="exit 1 if the committed template differs from a rebuild")
    args = parser.parse_args(argv)
    with tempfile.TemporaryDirectory() as tmp:
        tarballs = {name: fetch(name, version, pinned, Path(tmp)) for name, version, _, pinned in PACKAGES}
    page, manifest = build(tarballs)
    manifest_text = json.dumps(manifest, indent=2) + "\n"
    if args.check:
        same = TEMPLATE.is_file() and TEMPLATE.read_text(encoding="utf-8") == page and \
            MANIFEST.is_file() and MANIFEST.read_text(encoding="utf-8") == manifest_text
        print(f"{TEMPLATE.relative_to(ROOT)}: {'up to date' if same else 'differs from a rebuild: run without --check'}")
        return 0 if same else 1
    OUT.mkdir(parents=True, exist_ok=True)
    TEMPLATE.write_text(page, encoding="utf-8")
    MANIFEST.write_text(manifest_text, encoding="utf-8")
    print(f"wrote {TEMPLATE.relative_to(ROOT)} ({len(page.encode()) / 1e6:.2f} MB) and {MANIFEST.relative_to(ROOT)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
