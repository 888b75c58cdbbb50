"""tot's compiled kernels: ahead-of-time extension modules (numba.pycc), numba JIT as fallback.

The kernel modules (tot.solvers._lp3, tot.solvers.reachability, tot.constraints.mvc,
tot.constraints.phase, tot.allocation._simplex, tot.path.cubic, tot.hermite) decorate their kernels with ``@kernel()`` (a kernel called only by other
kernels) or ``@kernel("float64[:, ::1], int64, ...")`` (one called from Python: numba's argument
types, C layout ``::1`` or any layout ``:``). Importing them imports no numba.

On the first call of a kernel of a module (a *group*), tot loads that module's extension: its
kernels with a signature, compiled ahead of time by numba.pycc with their callees (from other
modules too) compiled in. It is named by a hash of the group's source files (and those of the
kernels it calls), the Python, numpy and numba versions and ``_BUILD_VERSION``, and kept in the package's
``__pycache__`` (like numba's cache), else ($XDG_CACHE_HOME or ~/.cache)/tot/kernels, or in
``$TOT_KERNELS_DIR``. Loading it takes about a millisecond, against numba's import and cache load
(about 1.3 s) for the JIT.

Where an extension is missing, ``TOT_KERNELS`` decides:

- ``auto`` (default): this process uses numba JIT (as before: compiled on the first run, then
  from numba's cache), and one background process (``python -m tot.kernels --missing``, detached,
  one core) builds the missing extensions for the next processes (the build costs about twice
  numba's JIT compile: doing it in the foreground would double the first run);
- ``aot``: build it now (in a subprocess) and use it;
- ``jit``: numba JIT only, no extension loaded or built (exactly as before AOT kernels).

A call runs the extension only if its arguments have exactly the signature's types (the
extension itself does not check them): numpy arrays of that dtype, dimension and layout, and
float / int scalars. Anything else, a kernel without a signature called from Python, no
numba.pycc or a failing build (no C compiler): the process switches to numba JIT with
``cache=True`` as before, every kernel name in tot's modules rebound to a numba dispatcher
(compiled callers find their callees through module globals). Why is kept in ``fallbacks``.
Both run numba's code for the same types: the same numbers bit for bit (tests/test_kernels.py).
``python -m tot.kernels`` builds every extension now (e.g. in a container image).
"""
from __future__ import annotations

import hashlib
import os
import subprocess
import sys
import threading
import time
import warnings
from types import FunctionType

ENV = "TOT_KERNELS"  # auto (default) | aot | jit, see the module docstring
DIR_ENV = "TOT_KERNELS_DIR"
MODULES = ("tot.solvers.reachability", "tot.constraints.mvc", "tot.constraints.phase",
           "tot.allocation._simplex", "tot.path.cubic", "tot.hermite")  # the kernel modules with extensions
_BUILD_VERSION = "1"  # part of the extensions' hash: change it when the build (_build_main) changes
_LOCK = threading.RLock()
_REGISTRY: dict[str, list["Kernel"]] = {}  # module -> its kernels, in definition order
_GROUPS: dict[str, object] = {}  # module -> loaded extension (None: unavailable)
_JIT: dict[str, bool] = {"on": False}
_BACKGROUND: list = []  # the background build (Popen), if this process started one
fallbacks: list[str] = []  # why this process uses numba JIT (empty: it does not)
build_listeners: list = []  # f(kind, module) before a build: kind "now" or "background"
build_seconds: dict[str, float] = {}  # module -> seconds of the builds this process waited for


def mode() -> str:
    m = os.environ.get(ENV, "").strip().lower()
    return m if m in ("aot", "jit") else "auto"


def kernel(sig: str | None = None, **options):
    """``@kernel(sig, **njit_options)``: a lazily compiled kernel (see the module docstring);
    ``cache=True`` is implied."""
    options.setdefault("cache", True)

    def wrap(fn):
        k = Kernel(fn, sig, options)
        _REGISTRY.setdefault(fn.__module__, []).append(k)
        if _JIT["on"] or mode() == "jit":
            _switch_to_jit(f"{ENV}=jit" if mode() == "jit" else "")
            return k.impl
        return k

    return wrap


class Kernel:
    """A kernel before its first call; afterwards its module global is the extension's function
    (behind an argument check) or a numba dispatcher, and this object forwards to it."""

    def __init__(self, fn, sig, options):
        self.py_func = fn
        self.sig = sig
        self.options = options
        self.module = fn.__module__
        self.__name__ = fn.__name__
        self.__qualname__ = fn.__qualname__
        self.__doc__ = fn.__doc__
        self.__wrapped__ = fn
        self.impl = None  # the extension's (checked) function or a numba dispatcher
        self.jit = None  # the numba dispatcher, once the process uses JIT

    def __call__(self, *args):
        impl = self.impl
        if impl is None:
            impl = _resolve(self)
        return impl(*args)

    def __repr__(self):
        return f"<tot kernel {self.module}.{self.__name__}>"


def _resolve(k: Kernel):
    with _LOCK:
        if k.impl is None and k.sig is not None:
            _load_group(k.module)
        if k.impl is None:
            _switch_to_jit(f"{k.module}: no ahead-of-time extension yet" if k.sig is not None else
                           f"{k.module}.{k.__name__} (no signature) called from Python")
        return k.impl


# -- the JIT fallback -----------------------------------------------------------------------------

def _switch_to_jit(reason: str) -> None:
    """Make every kernel (registered now or later) a numba dispatcher and rebind tot's globals."""
    with _LOCK:
        if reason and reason not in fallbacks:
            fallbacks.append(reason)
        import numba

        for ks in _REGISTRY.values():
            for k in ks:
                if k.jit is None:
                    k.jit = numba.njit(**k.options)(k.py_func)
                k.impl = k.jit
        if not _JIT["on"]:
            _JIT["on"] = True
            _rebind(lambda k: True)


def _rebind(which) -> None:
    """Every name in tot's modules bound to a kernel (its Kernel object or its extension wrapper)
    for which ``which(kernel)`` holds: bound to the kernel's ``impl`` now."""
    for name, mod in list(sys.modules.items()):
        if mod is None or not (name == "tot" or name.startswith("tot.")):
            continue
        d = getattr(mod, "__dict__", None)
        if not d:
            continue
        for attr, val in list(d.items()):
            k = _kernel_of(val)
            if k is not None and which(k) and k.impl is not None and val is not k.impl:
                d[attr] = k.impl


def _kernel_of(val) -> Kernel | None:
    """The kernel that ``val`` is (a Kernel or an extension wrapper made by :func:`_checked`)."""
    if isinstance(val, Kernel):
        return val
    if isinstance(val, FunctionType):
        return val.__dict__.get("_tot_kernel")
    return None


def _jit_call(k: Kernel, args, why: str):
    _switch_to_jit(why)
    return k.jit(*args)


# -- ahead-of-time extensions ---------------------------------------------------------------------

def _numba_stamp() -> str:
    """numba's version file (version and git revision), found without importing numba."""
    import importlib.machinery

    spec = importlib.machinery.PathFinder.find_spec("numba")
    if spec is None or not spec.submodule_search_locations:
        return "no numba"
    try:
        with open(os.path.join(list(spec.submodule_search_locations)[0], "_version.py"), "rb") as f:
            return hashlib.sha256(f.read()).hexdigest()
    except OSError:
        return "numba without _version.py"


def _cpu_stamp() -> str:
    """The host CPU (Linux: model and feature flags of the first CPU in /proc/cpuinfo), for
    extensions compiled for it; "" elsewhere (those are compiled for a generic CPU)."""
    try:
        with open("/proc/cpuinfo") as f:
            lines = f.read(1 << 16).splitlines()
    except OSError:
        return ""
    keys = ("model name", "flags", "Features", "CPU implementer", "CPU part")
    return "\n".join(dict.fromkeys(ln for ln in lines if ln.startswith(keys)))


def _sources(module: str) -> list[str]:
    """The files whose code the group's extension holds: the module's and those of the kernels it
    calls from other modules (found as kernels in its namespace)."""
    mod = sys.modules[module]
    files = {mod.__file__}
    for val in vars(mod).values():
        k = _kernel_of(val)
        if k is not None and k.module != module:
            files.add(sys.modules[k.module].__file__)
    return sorted(files)


def extension_name(module: str) -> str:
    """The extension module's name: the group and a hash of everything its machine code depends on."""
    import numpy as np

    h = hashlib.sha256()
    for part in (_BUILD_VERSION, sys.version, sys.platform, np.__version__, _numba_stamp(), _cpu_stamp()):
        h.update(part.encode() + b"\0")
    for f in _sources(module):
        with open(f, "rb") as fh:
            h.update(fh.read() + b"\0")
    return "_totk_" + module.removeprefix("tot.").replace(".", "_") + "_" + h.hexdigest()[:16]


def cache_dirs() -> list[str]:
    """Where extensions are looked for, and built in the first writable one: $TOT_KERNELS_DIR if
    set, else the package's __pycache__ and the user cache directory."""
    if os.environ.get(DIR_ENV):
        return [os.environ[DIR_ENV]]
    pkg = os.path.join(os.path.dirname(os.path.abspath(__file__)), "__pycache__")
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return [pkg, os.path.join(base, "tot", "kernels")]


def _file(name: str) -> str:
    import importlib.machinery

    return name + importlib.machinery.EXTENSION_SUFFIXES[0]


def _find(name: str, suffix: str | None = None) -> str | None:
    """The extension's file (or ``name + suffix``) in the cache directories, or None."""
    file = _file(name) if suffix is None else name + suffix
    return next((os.path.join(d, file) for d in cache_dirs() if os.path.exists(os.path.join(d, file))), None)


def _load_group(module: str) -> None:
    if module in _GROUPS:
        return
    _GROUPS[module] = None
    name = extension_name(module)
    path = _find(name)
    if path is None:
        failed = _find(name, ".failed")
        if failed is not None:  # an earlier build of this very source failed: not again (python -m tot.kernels retries)
            fallbacks.append(f"{module}: ahead-of-time build failed before (see {failed})")
            return
        if mode() != "aot":
            _build_in_background()
            return
        path = _build(module, name)
        if path is None:
            return
    try:
        ext = _import_extension(name, path)
    except Exception as err:  # noqa: BLE001 - a broken file: JIT instead
        fallbacks.append(f"{module}: {path} did not import ({err})")
        return
    _GROUPS[module] = ext
    for k in _REGISTRY[module]:
        if k.sig is not None and hasattr(ext, k.__name__):
            k.impl = _checked(k, getattr(ext, k.__name__))
    _rebind(lambda k: k.module == module)


def _import_extension(name: str, path: str):
    import importlib.util

    spec = importlib.util.spec_from_file_location(name, path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def _writable_dir() -> str | None:
    for d in cache_dirs():
        try:
            os.makedirs(d, exist_ok=True)
            if os.access(d, os.W_OK):
                return d
        except OSError:
            continue
    return None


def _locked(path: str, block: bool = True):
    """An exclusive lock on ``path`` (flock; a no-op where there is none), or None if ``block``
    is False and another process holds it."""
    f = open(path, "a")
    try:
        import fcntl

        fcntl.flock(f, fcntl.LOCK_EX if block else fcntl.LOCK_EX | fcntl.LOCK_NB)
    except ImportError:
        pass
    except OSError:
        f.close()
        return None
    return f


def _build(module: str, name: str) -> str | None:
    """Build the group's extension (a subprocess) in the first writable cache directory; its
    path, or None (the reason appended to ``fallbacks``, a warning once)."""
    import tempfile

    d = _writable_dir()
    if d is None:
        return _build_failed(module, "no writable cache directory")
    final = os.path.join(d, _file(name))
    with _locked(os.path.join(d, name + ".lock")):  # another process building the same: wait for it
        if os.path.exists(final):
            return final
        for f in build_listeners:
            f("now", module)
        with tempfile.TemporaryDirectory(dir=d, prefix=name + ".tmp") as tmp:
            env = {**os.environ, ENV: "jit", "CFLAGS": (os.environ.get("CFLAGS", "") + " -g0").strip()}
            root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
            env["PYTHONPATH"] = os.pathsep.join([root, *filter(None, [env.get("PYTHONPATH")])])
            t0 = time.perf_counter()
            try:
                proc = subprocess.run([sys.executable, "-m", "tot.kernels", "--build", module, name, tmp], env=env,
                                      stdin=subprocess.DEVNULL, capture_output=True, text=True, timeout=1800)
            except (OSError, subprocess.SubprocessError) as err:
                return _build_failed(module, str(err), os.path.join(d, name + ".failed"))
            built = os.path.join(tmp, _file(name))
            if proc.returncode != 0 or not os.path.exists(built):
                tail = (proc.stderr or proc.stdout).strip().splitlines()[-1:] or ["no output"]
                return _build_failed(module, f"build failed: {tail[0][:300]}", os.path.join(d, name + ".failed"),
                                     proc.stderr + proc.stdout)
            os.replace(built, final)  # atomic: readers see the whole file or none
            try:
                os.remove(os.path.join(d, name + ".failed"))
            except OSError:
                pass
            build_seconds[module] = time.perf_counter() - t0
    _remove_stale(d, name)
    return final


def _build_in_background() -> None:
    """Start (once per process) a detached ``python -m tot.kernels --missing``."""
    if _BACKGROUND or _writable_dir() is None:
        return
    env = dict(os.environ)
    env.pop(ENV, None)
    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    env["PYTHONPATH"] = os.pathsep.join([root, *filter(None, [env.get("PYTHONPATH")])])
    try:
        _BACKGROUND.append(subprocess.Popen([sys.executable, "-m", "tot.kernels", "--missing"], env=env,
                                            stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL,
                                            stderr=subprocess.DEVNULL, start_new_session=True))
    except OSError:
        return
    for f in build_listeners:
        f("background", None)


def build_missing(block: bool = True) -> list[str]:
    """Build every group's missing extension now (one at a time); the modules built. With
    ``block`` False: nothing if another process is doing this already."""
    import importlib

    d = _writable_dir()
    if d is None:
        return []
    guard = _locked(os.path.join(d, "_totk_build_missing.lock"), block=block)
    if guard is None:
        return []
    built = []
    with guard:
        for module in MODULES:
            importlib.import_module(module)
            name = extension_name(module)
            if _find(name) is None and (block or _find(name, ".failed") is None) and _build(module, name) is not None:
                built.append(module)
    return built


def _remove_stale(folder: str, name: str) -> None:
    """Older builds of the same group (other hashes) in that folder."""
    import shutil

    stem = name[:-16]
    for f in os.listdir(folder):
        path = os.path.join(folder, f)
        try:
            if ".tmp" in f:  # a build directory left by a killed build (an hour old: not running)
                if f.startswith("_totk_") and time.time() - os.path.getmtime(path) > 3600:
                    shutil.rmtree(path, ignore_errors=True)
            elif f.startswith(stem) and not f.startswith(name):
                os.remove(path)
        except OSError:
            pass


def _build_failed(module: str, why: str, marker: str | None = None, log: str = "") -> None:
    """Record why (``fallbacks``, a warning once per process, and the ``marker`` file with the
    build's output, so that later processes do not try the same build again)."""
    msg = f"{module}: ahead-of-time kernels unavailable ({why}); using numba JIT"
    fallbacks.append(msg)
    if marker is not None:
        try:
            with open(marker, "w") as f:
                f.write(msg + "\n\n" + log[-20000:])
        except OSError:
            pass
    if not any("ahead-of-time kernels unavailable" in f for f in fallbacks[:-1]):
        warnings.warn(f"tot: {msg}", RuntimeWarning, stacklevel=4)
    return None


# -- argument checks --------------------------------------------------------------------------------

def _split_top(sig: str) -> list[str]:
    parts, depth, cur = [], 0, ""
    for ch in sig:
        if ch == "," and depth == 0:
            parts.append(cur.strip())
            cur = ""
            continue
        depth += ch == "["
        depth -= ch == "]"
        cur += ch
    if cur.strip():
        parts.append(cur.strip())
    return parts


def _arg_check(a: str, t: str) -> str:
    """A Python expression: argument ``a`` has numba type ``t`` (the parser knows what tot uses)."""
    t = t.replace(" ", "")
    if "[" in t:
        dtype, dims = t[:-1].split("[")
        dims = dims.split(",")
        cond = f"type({a}) is _nd and ({a}.dtype is _{dtype} or {a}.dtype == _{dtype}) and {a}.ndim == {len(dims)}"
        if dims[-1] == "::1":
            cond += f" and {a}.flags.c_contiguous"
        elif any(x != ":" for x in dims):
            raise ValueError(f"unsupported array type {t!r}")
        return cond
    scalars = {"float64": ("_pyfloat", "_npfloat"), "int64": ("_pyint", "_npint"), "boolean": ("_pybool", "_npbool")}
    if t not in scalars:
        raise ValueError(f"unsupported argument type {t!r}")
    py, npy = scalars[t]
    return f"(type({a}) is {py} or type({a}) is {npy})"


def _checked(k: Kernel, fast):
    """``fast`` (the extension's function) behind a check of the argument types; other calls go to
    numba JIT."""
    import numpy as np

    types = _split_top(k.sig)
    args = [f"a{i}" for i in range(len(types))]
    cond = " and ".join(_arg_check(a, t) for a, t in zip(args, types))
    ns = {"_nd": np.ndarray, "_fast": fast, "_pyfloat": float, "_pyint": int, "_pybool": bool, "_npfloat": np.float64,
          "_npint": np.int64, "_npbool": np.bool_, "_float64": np.dtype(np.float64), "_int64": np.dtype(np.int64),
          "_boolean": np.dtype(np.bool_), "_slow": lambda *a: _jit_call(k, a, f"{k.module}.{k.__name__}: arguments outside its signature "
                                               f"({', '.join(_typename(x) for x in a)})")}
    al = ", ".join(args)
    src = (f"def {k.__name__}({al}):\n"
           f"    if {cond}:\n"
           f"        return _fast({al})\n"
           f"    return _slow({al})\n")
    exec(compile(src, f"<tot kernel {k.__name__}>", "exec"), ns)
    f = ns[k.__name__]
    f._tot_kernel = k
    f.__doc__ = k.__doc__
    f.__module__ = k.module
    f.__wrapped__ = k.py_func
    return f


def _typename(x) -> str:
    if hasattr(x, "dtype") and hasattr(x, "ndim"):
        return f"{x.dtype}[{x.ndim}d{', C' if getattr(x, 'flags', None) is not None and x.flags.c_contiguous else ''}]"
    return type(x).__name__


# -- the build (child process) ----------------------------------------------------------------------

def _build_main(module: str, name: str, out_dir: str) -> None:
    """Compile the group's kernels with a signature into ``out_dir/<name><suffix>`` (run with
    TOT_KERNELS=jit: the callees are numba dispatchers in their modules' globals)."""
    import importlib

    warnings.simplefilter("ignore")  # numba.pycc's pending-deprecation warning
    importlib.import_module(module)
    from numba.pycc import CC

    cc = CC(name)
    cc.output_dir = out_dir
    cc.verbose = False
    if _cpu_stamp():  # this CPU's instructions, like numba's JIT (the name's hash holds the CPU)
        cc.target_cpu = "host"
    for k in _REGISTRY[module]:
        if k.sig is not None:
            cc.export(k.__name__, f"({k.sig},)")(k.py_func)
    _reuse_mixins(cc, os.path.dirname(os.path.abspath(out_dir)))
    cc.compile()


def _reuse_mixins(cc, folder: str) -> None:
    """numba.pycc compiles its C runtime (NRT, typed containers: the same for every extension)
    with the C compiler for every extension: keep those object files in ``folder`` and reuse them
    (keyed by numba, Python and the C flags); only modulemixin.c, which holds the module's name, is
    compiled each time. Uses pycc's CC._compile_mixins / _get_mixin_sources; anything unexpected:
    pycc compiles everything as usual."""
    import shutil
    import tempfile

    try:
        compile_mixins, sources = cc._compile_mixins, cc._get_mixin_sources()
    except Exception:  # noqa: BLE001 - another pycc: no reuse
        return
    own = [f for f in sources if os.path.basename(f) == "modulemixin.c"]
    if len(own) != 1:
        return
    key = hashlib.sha256("\0".join([_numba_stamp(), sys.version, os.environ.get("CFLAGS", ""), *sources]).encode())
    kept = os.path.join(folder, "_totk_mixins_" + key.hexdigest()[:16])
    objs = sorted(os.path.join(kept, f) for f in os.listdir(kept)) if os.path.isdir(kept) else []
    if len(objs) == len(sources) - 1:
        def reuse(build_dir):
            cc._get_mixin_sources = lambda: own
            return compile_mixins(build_dir) + objs

        cc._compile_mixins = reuse
        return

    def compile_and_keep(build_dir):
        built = compile_mixins(build_dir)
        shared = [f for f in built if not os.path.basename(f).startswith("modulemixin.")]
        tmp = None
        try:
            if len(shared) == len(sources) - 1:
                tmp = tempfile.mkdtemp(dir=folder, prefix="_totk_mixins.tmp")
                for i, f in enumerate(shared):
                    shutil.copy(f, os.path.join(tmp, f"{i:02d}_{os.path.basename(f)}"))
                os.replace(tmp, kept)  # atomic; fails (harmlessly) if another build kept them first
        except OSError:
            if tmp is not None:
                shutil.rmtree(tmp, ignore_errors=True)
        return built

    cc._compile_mixins = compile_and_keep


if __name__ == "__main__":  # the registry lives in tot.kernels, not in this __main__ copy
    import tot.kernels as _k

    if sys.argv[1:2] == ["--build"]:  # one group, into a directory (by _build, with TOT_KERNELS=jit)
        _k._build_main(*sys.argv[2:5])
    else:  # every missing extension; --missing: not if another process is at it already
        if sys.argv[1:2] == ["--missing"] and hasattr(os, "nice"):
            os.nice(19)  # the background build: the foreground process (JIT) keeps the cores
        print("built:", ", ".join(_k.build_missing(block=sys.argv[1:2] != ["--missing"])) or "nothing")
