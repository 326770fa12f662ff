"""The native loops (_sampler.c: the sampling loop and the directional-derivative Jacobian): built
into the package by its install, else compiled once per machine with the C compiler on PATH (cc,
or $CC) into the temporary folder. Without either, None: the callers then make the same calls
from Python, slower."""
import ctypes
import hashlib
import logging
import os
import pathlib
import shutil
import subprocess
import tempfile

_HERE = pathlib.Path(__file__).resolve().parent
_SOURCE = _HERE / "_sampler.c"
_LIBRARY = "_sampler.so"
_loaded = None
_library = None
_tried = False
log = logging.getLogger("flexarm")


def _compile(path=_SOURCE, stem="sampler"):
    """The C file `path` compiled once per machine and content into the temporary folder (its
    path), or None without a C compiler."""
    source = path.read_bytes()
    digest = hashlib.sha256(source).hexdigest()[:16]
    folder = pathlib.Path(tempfile.gettempdir()) / f"flexarm_native_{os.getuid() if hasattr(os, 'getuid') else 0}"
    target = folder / f"{stem}-{digest}.so"
    if target.is_file():
        return target
    compiler = os.environ.get("CC") or shutil.which("cc") or shutil.which("gcc")
    if compiler is None:
        return None
    folder.mkdir(parents=True, exist_ok=True)
    partial = folder / f"{stem}-{digest}.{os.getpid()}.part"
    result = subprocess.run([compiler, "-O2", "-shared", "-fPIC", "-o", str(partial), str(path)],
                            capture_output=True, text=True)
    if result.returncode != 0:
        log.warning("flexarm: compiling %s failed (%s); its loop runs in Python", path.name, result.stderr.strip()[:200])
        return None
    os.replace(partial, target)
    return target


def library_path():
    """The shared library of the sampling loop: the installed one, else one compiled here."""
    installed = _HERE / _LIBRARY
    if installed.is_file():
        return installed
    if not _SOURCE.is_file():
        return None
    return _compile()


def _load():
    global _library, _tried
    if not _tried:
        _tried = True
        try:
            path = library_path()
        except OSError as e:
            log.warning("flexarm: no native sampling loop (%s); sampling from Python", e)
            path = None
        if path is not None:
            _library = ctypes.CDLL(str(path))
    return _library


def sampler():
    """flexarm_sample from _sampler.c as a ctypes function, or None where it cannot be had."""
    global _loaded
    if _loaded is None and _load() is not None:
        function = _library.flexarm_sample
        function.restype = ctypes.c_int
        function.argtypes = [ctypes.c_void_p, ctypes.c_void_p, ctypes.c_void_p, ctypes.c_double, ctypes.c_long,
                             ctypes.POINTER(ctypes.c_uint), ctypes.c_size_t, ctypes.c_void_p,
                             ctypes.POINTER(ctypes.c_long), ctypes.POINTER(ctypes.c_int)]
        _loaded = function
    return _loaded


_jacobian = None


def jacobian():
    """flexarm_jacobian from _sampler.c as a ctypes function, or None where it cannot be had."""
    global _jacobian
    if _jacobian is None and _load() is not None:
        function = getattr(_library, "flexarm_jacobian", None)
        if function is not None:
            function.restype = ctypes.c_int
            function.argtypes = [ctypes.c_void_p, ctypes.c_void_p, ctypes.c_void_p, ctypes.c_size_t, ctypes.c_void_p,
                                 ctypes.c_size_t, ctypes.c_void_p, ctypes.c_void_p, ctypes.POINTER(ctypes.c_long)]
        _jacobian = function
    return _jacobian
