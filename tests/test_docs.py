"""The documentation site builds without a warning (issue 16).

``sphinx-build -W`` turns every warning — a malformed docstring, a broken cross-reference in a
page, a module that fails to import — into an error.  The API pages must exist for the key
functions, and the errata page is generated from :data:`proofs_check.errata.ERRATA`.
"""

import subprocess
import sys

import pytest
from project_modules import ROOT, module_paths

DOCS = ROOT / "docs"

#: (page, object id) pairs that the API reference must contain.
API_OBJECTS = [
    ("api/synth.certify.network.html", "synth.certify.network.certify_network"),
    ("api/synth.certify.tune.html", "synth.certify.tune.tune"),
    ("api/synth.theorem24.html", "synth.theorem24.theorem24"),
    ("api/synth.certify.search.html", "synth.certify.search.certify"),
    ("api/sim_validate.simulate.html", "sim_validate.simulate.simulate"),
    ("api/sim_validate.exact.html", "sim_validate.exact.run_exact"),
    ("api/proofs_check.errata.html", "proofs_check.errata.Erratum"),
]


def test_every_public_module_has_an_api_page():
    # a module added, moved or renamed needs its page (and a page of a module that is gone
    # fails the build): the API reference lists the modules explicitly
    # every public module and subpackage (the three top-level packages have no page)
    modules = {name for name in module_paths() if "." in name
               and not any(part.startswith("_") for part in name.split("."))}
    pages = {p.stem for p in (DOCS / "api").glob("*.rst")} - {"index"}
    assert modules - pages == set(), "modules without an API page"
    assert pages - modules == set(), "API pages of no module"


@pytest.fixture(scope="module")
def site(tmp_path_factory):
    out = tmp_path_factory.mktemp("html")
    proc = subprocess.run(
        [sys.executable, "-m", "sphinx", "-W", "--keep-going", "-q", "-j", "1", "-b", "html",
         "-d", str(out / ".doctrees"), str(DOCS), str(out)],
        capture_output=True, text=True, cwd=ROOT, timeout=300, check=False)
    assert proc.returncode == 0, f"sphinx-build failed:\n{proc.stderr}{proc.stdout}"
    return out


@pytest.mark.parametrize("page,object_id", API_OBJECTS, ids=[o for _, o in API_OBJECTS])
def test_api_page_documents(site, page, object_id):
    html = (site / page).read_text(encoding="utf-8")
    assert f'id="{object_id}"' in html


def test_theory_pages_exist(site):
    for name in ("model", "theorem24", "certificates", "simulation", "errata", "formats"):
        assert (site / f"{name}.html").is_file(), name


def test_errata_page_lists_every_erratum(site):
    from proofs_check.errata import ERRATA
    from proofs_check.registry import select

    select()  # the check modules register their errata on import
    html = (site / "errata.html").read_text(encoding="utf-8")
    missing = [e.id for e in ERRATA if e.id not in html]
    assert not missing
