"""Issue 30: bounded inputs, private caches, stored programs loaded only from the user's own files,
the viewer on loopback. Each test fails on the code before the fix (41cb5ab)."""

from __future__ import annotations

import os
import stat
import time

import numpy as np
import pytest
import trimesh

from scoopjax import cli, io

BIG_MB = 300  # over the 256 MiB cloud / mesh limit
REFUSE_S = 1.0  # the bound on a refusal (reported, not asserted: no timing in tests)


def _sparse(path, mib: int):
    """A file of ``mib`` MiB that takes no disk (a hole): only its size is real."""
    with open(path, "wb") as f:
        f.truncate(mib * 2**20)
    return path


@pytest.mark.parametrize("suffix", [".npy", ".ply", ".pcd", ".xyz", ".obj", ".stl"])
def test_oversized_input_is_refused_from_its_size(tmp_path, suffix):
    p = _sparse(tmp_path / f"huge{suffix}", BIG_MB)
    with pytest.raises(ValueError) as e:
        io.load_points(p)
    msg = str(e.value)
    assert msg.startswith(str(p)) and "more than the limit of 256 MiB" in msg and io.ENV_MAX_MB in msg
    assert "\n" not in msg


def test_the_limit_is_raised_by_the_environment(tmp_path, monkeypatch):
    p = tmp_path / "cloud.npy"
    np.save(p, np.random.default_rng(0).normal(size=(1000, 3)) * 0.01)  # 24 kB
    monkeypatch.setenv(io.ENV_MAX_MB, "0.01")  # 10 kB
    with pytest.raises(ValueError, match="more than the limit of 0.01 MiB"):
        io.load_points(p)
    monkeypatch.setenv(io.ENV_MAX_MB, "1")
    assert io.load_points(p).shape == (1000, 3)
    monkeypatch.setenv(io.ENV_MAX_MB, "lots")
    with pytest.raises(ValueError, match="SCOOPJAX_MAX_INPUT_MB='lots': give a positive number"):
        io.load_points(p)


def test_cli_refuses_an_oversized_cloud_with_one_line_and_exit_1(tmp_path, capsys):
    p = _sparse(tmp_path / "huge.npy", BIG_MB)
    t0 = time.perf_counter()
    code = cli.main(["plan", str(p), "--plane-normal", "0", "0", "1"])
    elapsed = time.perf_counter() - t0
    err = capsys.readouterr().err.strip().splitlines()
    assert code == cli.EXIT_BAD_INPUT
    assert len(err) == 1 and err[0].startswith("scoopjax plan: error: ") and "more than the limit" in err[0]
    print(f"refused in {elapsed:.3f} s (bound {REFUSE_S} s)")


def test_a_mesh_over_the_face_limit_is_refused_before_parsing(tmp_path):
    # A PLY header claiming 2 M faces over a tiny body: refused from the header, before trimesh parses
    # it (a parse would fail differently: the body is short).
    p = tmp_path / "scan.ply"
    p.write_bytes(b"ply\nformat binary_little_endian 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
                  b"property float z\nelement face 2000000\nproperty list uchar int vertex_indices\nend_header\n"
                  + np.zeros(9, "<f4").tobytes())
    with pytest.raises(ValueError, match=r"scan.ply: the mesh has 2000000 faces, more than the limit of 1000000"):
        io.load_points(p)


@pytest.mark.parametrize("suffix", ["stl", "ply", "off", "obj", "glb"])
def test_the_face_limit_holds_for_every_mesh_format(tmp_path, suffix, monkeypatch):
    m = trimesh.creation.icosphere(subdivisions=2, radius=0.03)  # 320 faces
    p = tmp_path / f"ball.{suffix}"
    m.export(p)
    assert io.header_face_count(p) in (len(m.faces), None)
    monkeypatch.setenv(io.ENV_MAX_FACES, "319")
    with pytest.raises(ValueError, match="the mesh has 320 faces, more than the limit of 319"):
        io.load_points(p)
    monkeypatch.setenv(io.ENV_MAX_FACES, "320")
    assert io.load_points(p, n_samples=100).shape == (100, 3)


def test_a_compressed_pcd_cannot_unpack_past_the_limit(tmp_path, monkeypatch):
    head = "\n".join(["VERSION 0.7", "FIELDS x y z", "SIZE 4 4 4", "TYPE F F F", "COUNT 1 1 1", "WIDTH 10",
                      "HEIGHT 1", "POINTS 10", "DATA binary_compressed"]) + "\n"
    p = tmp_path / "bomb.pcd"
    p.write_bytes(head.encode() + np.array([4, 2**31], "<u4").tobytes() + b"\x00" * 4)  # claims 2 GiB unpacked
    with pytest.raises(ValueError, match="unpacks to 2.05e\\+03 MiB, more than the limit"):
        io.load_points(p)


def test_a_cloud_with_inf_and_nan_names_the_file_and_the_bad_values(tmp_path):
    p = tmp_path / "bad.xyz"
    pts = np.full((5, 3), 0.01)
    pts[2, 0], pts[4, 1] = np.inf, np.nan
    np.savetxt(p, pts)
    with pytest.raises(ValueError) as e:
        io.load_points(p)
    assert str(e.value) == (f"{p}: 2 of 5 points have non-finite coordinates (1 +inf, 1 nan; the first is row 2: "
                            "[inf, 0.01, 0.01]); remove those rows from the file")
    assert "--scale" not in str(e.value)


def test_a_pcd_drops_its_nan_pixels_but_refuses_inf(tmp_path):
    head = "\n".join(["VERSION 0.7", "FIELDS x y z", "SIZE 4 4 4", "TYPE F F F", "COUNT 1 1 1", "WIDTH 3",
                      "HEIGHT 1", "POINTS 3", "DATA ascii"])
    p = tmp_path / "org.pcd"
    p.write_text(head + "\n0.01 0.02 0.03\nnan nan nan\n0.02 0.02 0.03\n")
    assert io.load_points(p).shape == (2, 3)
    p.write_text(head + "\n0.01 0.02 0.03\ninf 0 0\n0.02 0.02 0.03\n")
    with pytest.raises(ValueError, match="1 of 3 points have non-finite coordinates \\(1 \\+inf"):
        io.load_points(p)


# ------------------------------------------------------------------------------ caches

from scoopjax import cache  # noqa: E402

_JAX_KEYS = ("jax_compilation_cache_dir", "jax_persistent_cache_min_compile_time_secs",
             "jax_persistent_cache_min_entry_size_bytes", "jax_compilation_cache_max_size")


@pytest.fixture
def jax_settings():
    """Restore JAX's cache settings and scoopjax's stored-program state after the test."""
    import jax

    before = {k: getattr(jax.config, k) for k in _JAX_KEYS}
    aot, loaded, warned = cache._AOT_DIR, dict(cache._LOADED), set(cache._WARNED)
    cache._WARNED.clear()
    yield
    for k, v in before.items():
        jax.config.update(k, v)
    cache._AOT_DIR, cache._LOADED, cache._WARNED = aot, loaded, warned


def _mode(p) -> int:
    return stat.S_IMODE(os.stat(p).st_mode)


def test_cache_folders_are_created_private(tmp_path, jax_settings):
    root = tmp_path / "home" / "cache"  # two missing levels
    assert cache.enable({cache.ENV: str(root)}) == root
    for d in (tmp_path / "home", root, root / "aot", root / "coacd"):
        assert _mode(d) == 0o700, d
    assert cache.coacd_dir({cache.ENV: str(root)}) == root / "coacd"  # not root/../coacd


@pytest.mark.parametrize("how", ["group-writable", "other-uid-file"])
def test_an_untrusted_jax_cache_folder_is_not_used(tmp_path, jax_settings, capsys, how):
    import jax

    root = cache.private_dir(tmp_path / "c")
    if how == "group-writable":
        os.chmod(root, 0o770)
    else:
        if os.getuid() != 0:
            pytest.skip("chown to another uid needs root")
        (root / "jit_f-planted-cache").write_bytes(b"planted")
        os.chown(root / "jit_f-planted-cache", os.getuid() + 4242, -1)
    before = jax.config.jax_compilation_cache_dir
    assert cache.enable({cache.ENV: str(root)}) is None
    assert jax.config.jax_compilation_cache_dir == before and not cache.aot_enabled()
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("scoopjax: warning: not using the compile cache")


def _stored(tmp_path, monkeypatch):
    """A real stored program of a small function in tmp_path/cache/aot; returns (fn, args, treedef, file)."""
    import jax
    import jax.numpy as jnp

    def fn(a):
        return a * 2.0 + 1.0

    x = jnp.arange(5.0, dtype=jnp.float32)
    treedef = jax.tree_util.tree_structure(fn(x))
    root = cache.private_dir(tmp_path / "cache")
    monkeypatch.setattr(cache, "_AOT_DIR", root / "aot")
    monkeypatch.setattr(cache, "_LOADED", {})
    cache.aot_call("t", fn, (x,), "", treedef)
    (f,) = (root / "aot").glob("t-*.jaxexec")
    return fn, (x,), treedef, f


@pytest.mark.parametrize("how", ["trusted", "group-writable folder", "world-writable file", "other uid"])
def test_a_planted_stored_program_is_loaded_only_from_the_users_own_files(tmp_path, monkeypatch, jax_settings,
                                                                            capsys, how):
    fn, args, treedef, f = _stored(tmp_path, monkeypatch)
    f.write_bytes(b"PLANTED")  # what another user would put there
    if how == "group-writable folder":
        os.chmod(f.parent, 0o770)
    elif how == "world-writable file":
        os.chmod(f, 0o666)
    elif how == "other uid":
        if os.getuid() != 0:
            pytest.skip("chown to another uid needs root")
        os.chown(f, os.getuid() + 4242, -1)
    cache._LOADED.clear()
    loaded = []
    real = cache._load_stored  # every load of stored bytes goes through it
    monkeypatch.setattr(cache, "_load_stored", lambda blob, *a: (loaded.append(bytes(blob)), real(blob, *a))[1])
    capsys.readouterr()
    out = cache.aot_call("t", fn, args, "", treedef)
    np.testing.assert_array_equal(np.asarray(out), np.asarray(fn(*args)))  # recompiled, right answer
    err = capsys.readouterr().err.strip().splitlines()
    if how == "trusted":  # the control: the file is read (and, being junk, replaced)
        assert b"PLANTED" in loaded and not err
        return
    assert b"PLANTED" not in loaded
    assert len(err) == 1 and err[0].startswith(f"scoopjax: warning: ignoring the stored program {f}")
    if how == "group-writable folder":
        assert f.read_bytes() == b"PLANTED"  # nothing stored into a folder others may write


def test_coacd_cache_lands_in_the_cache_folder(tmp_path, monkeypatch):
    """Issue 28: in $SCOOPJAX_CACHE_DIR/coacd (it was $SCOOPJAX_CACHE_DIR/../coacd), a private folder
    even when nothing turned the compile cache on (API use)."""
    from scoopjax.sim import mesh

    monkeypatch.setenv(cache.ENV, str(tmp_path / "c"))
    assert mesh._cache_root() == tmp_path / "c" / "coacd"
    assert _mode(tmp_path / "c" / "coacd") == 0o700 and _mode(tmp_path / "c") == 0o700


@pytest.mark.parametrize("command", [["plan", "{p}", "--plane-normal", "0", "0", "1"], ["simulate", "{p}", "--object", "box"]])
def test_a_fresh_process_refuses_an_oversized_input_before_importing_jax(tmp_path, command):
    """The size check runs on the parsed arguments before JAX is imported (so the refusal is quick
    in a new process; the time is reported by the print, not asserted)."""
    import subprocess
    import sys

    p = _sparse(tmp_path / ("huge.npy" if command[0] == "plan" else "huge.json"), BIG_MB)
    argv = [a.format(p=p) for a in command]
    code = ("import sys, time; t0 = time.perf_counter(); from scoopjax.cli import main; rc = main(%r); "
            "print(rc, 'jax' in sys.modules, round(time.perf_counter() - t0, 3))" % (argv,))
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    rc, jax_imported, seconds = out.stdout.split()
    assert (int(rc), jax_imported) == (cli.EXIT_BAD_INPUT, "False"), out.stderr
    assert out.stderr.count("\n") == 1 and "more than the limit" in out.stderr
    print(f"{command[0]}: refused in {seconds} s in a fresh process (bound {REFUSE_S} s)")
