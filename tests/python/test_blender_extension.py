"""The Blender add-on's two packages, as the build makes them: the 3.4 add-on zip (one
folder, bbw_blender/, Install from disk) and the 4.2+ extension zip (blender_manifest.toml
at the zip's root next to __init__.py, what Blender's extension installer reads). Blender
4.2 is not on the test machine (Debian's is 3.4), so the extension's manifest is checked
against the schema's rules here: required fields, their forms, version = bl_info's."""
import ast
import os
import re
import tomllib
import zipfile

import pytest

EXT = os.environ.get("BBW_EXTENSION_ZIP", "")
ADDON = os.environ.get("BBW_ADDON_ZIP", "")
pytestmark = pytest.mark.skipif(not (EXT and os.path.exists(EXT)),
                                reason="no extension zip (BBW_EXTENSION_ZIP) in this build")

REQUIRED = {"schema_version": str, "id": str, "version": str, "name": str, "tagline": str,
            "maintainer": str, "type": str, "blender_version_min": str, "license": list}


def bl_info_version(source):
    tree = ast.parse(source)
    for node in tree.body:
        if isinstance(node, ast.Assign) and any(getattr(t, "id", "") == "bl_info"
                                                for t in node.targets):
            info = ast.literal_eval(node.value)
            return ".".join(str(x) for x in info["version"])
    raise AssertionError("no bl_info")


def test_extension_zip_layout_is_what_the_installer_expects():
    with zipfile.ZipFile(EXT) as z:
        names = z.namelist()
        assert "blender_manifest.toml" in names  # at the root, not inside a folder
        assert "__init__.py" in names and "core.py" in names
        assert any(re.fullmatch(r"bbw/_bbw\..*\.so", n) for n in names), names
        assert "bbw/__init__.py" in names
        assert not any("__pycache__" in n or n.endswith(".pyc") for n in names)
        assert not any(n.startswith("/") or ".." in n.split("/") for n in names)
        manifest = tomllib.loads(z.read("blender_manifest.toml").decode())
        init = z.read("__init__.py").decode()
    for key, kind in REQUIRED.items():
        assert isinstance(manifest.get(key), kind), key
    assert manifest["schema_version"] == "1.0.0"
    assert manifest["id"].isidentifier() and manifest["id"] == "bbw_blender"
    assert re.fullmatch(r"\d+\.\d+\.\d+", manifest["version"])
    assert manifest["version"] == bl_info_version(init)
    assert manifest["type"] == "add-on"
    assert manifest["blender_version_min"] == "4.2.0"
    assert 0 < len(manifest["tagline"]) <= 64 and manifest["tagline"][-1].isalnum()
    assert manifest["license"] and all(x.startswith("SPDX:") for x in manifest["license"])
    assert set(manifest.get("platforms", [])) <= {"windows-x64", "windows-arm64", "macos-x64",
                                                   "macos-arm64", "linux-x64"}
    assert manifest.get("tags", []) == ["Rigging"]
    # An extension registers as an add-on does.
    tree = ast.parse(init)
    funcs = {n.name for n in tree.body if isinstance(n, ast.FunctionDef)}
    assert {"register", "unregister"} <= funcs


def test_addon_zip_is_one_folder_with_the_same_files():
    with zipfile.ZipFile(ADDON) as z:
        names = z.namelist()
    with zipfile.ZipFile(EXT) as z:
        ext = z.namelist()
    assert all(n.startswith("bbw_blender/") for n in names), names
    inner = {n[len("bbw_blender/"):] for n in names} - {""}
    assert inner == set(ext) - {"blender_manifest.toml"}
