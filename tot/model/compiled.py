"""Compiled batch evaluation of a model's CasADi functions (C code generation, gcc, ctypes).

``batch_function(fn)`` returns ``call(*inputs) -> outputs`` that evaluates ``fn`` at K points in
one C loop: inputs (K, n_i) float arrays (one row per point), outputs (K, rows, cols) (column
vectors: (K, rows)), no per-point Python and no DM conversion. The C source is CasADi's code
generation of ``fn`` (outputs densified) plus a small loop; it is compiled once with
``cc -O2 -shared`` and cached by a hash of the function (its serialization), the CasADi version
and the flags in the user cache directory (``$TOT_CACHE_DIR``, else platformdirs' user cache
dir, else ``~/.cache/tot``), so a model is compiled once per machine, not per process.

Where there is no C compiler, or anything fails (or ``TOT_NO_COMPILE=1``), ``batch_function``
returns a fallback with the same interface built on ``fn.map`` (CasADi's virtual machine), and
says so once (a warning). Both evaluate the same expression graph with the same floating-point
operations; tests/test_compiled.py pins their agreement to 1e-12.
"""
from __future__ import annotations

import ctypes
import hashlib
import os
import shutil
import subprocess
import tempfile
import threading
import warnings
from pathlib import Path

import casadi as ca
import numpy as np

CFLAGS = ("-O2", "-shared", "-fPIC", "-fno-fast-math", "-ffp-contract=off")
_WARNED = False
_LOCK = threading.Lock()
_LIBS: dict[str, ctypes.CDLL] = {}

_LOOP = r"""
/* tot: evaluate {name} at K points; argument i of point k at in[i] + k * in_sz[i], result j at
   out[j] + k * out_sz[j] (dense, column-major per point). */
CASADI_SYMBOL_EXPORT int tot_batch_{name}(long long K, const casadi_real* const* in, const long long* in_sz,
                                          casadi_real* const* out, const long long* out_sz) {{
  casadi_int sz_arg, sz_res, sz_iw, sz_w;
  const casadi_real** arg;
  casadi_real** res;
  casadi_int* iw;
  casadi_real* w;
  long long k;
  int i, flag = 0;
  {name}_work(&sz_arg, &sz_res, &sz_iw, &sz_w);
  arg = (const casadi_real**)malloc(sizeof(casadi_real*) * (sz_arg + {n_in} + 1));
  res = (casadi_real**)malloc(sizeof(casadi_real*) * (sz_res + {n_out} + 1));
  iw = (casadi_int*)malloc(sizeof(casadi_int) * (sz_iw + 1));
  w = (casadi_real*)malloc(sizeof(casadi_real) * (sz_w + 1));
  if (!arg || !res || !iw || !w) {{ flag = 1; goto done; }}
  for (k = 0; k < K; ++k) {{
    for (i = 0; i < {n_in}; ++i) arg[i] = in[i] + k * in_sz[i];
    for (i = 0; i < {n_out}; ++i) res[i] = out[i] + k * out_sz[i];
    if ({name}(arg, res, iw, w, 0)) {{ flag = 2; break; }}
  }}
done:
  free(arg); free(res); free(iw); free(w);
  return flag;
}}
"""


def cache_dir() -> Path:
    """Where compiled models are kept: $TOT_CACHE_DIR, platformdirs' user cache dir, ~/.cache/tot."""
    env = os.environ.get("TOT_CACHE_DIR")
    if env:
        return Path(env)
    try:
        import platformdirs

        return Path(platformdirs.user_cache_dir("tot")) / "compiled"
    except ImportError:
        base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
        return Path(base) / "tot" / "compiled"


def _compiler() -> str | None:
    return shutil.which(os.environ.get("CC", "cc")) or shutil.which("gcc") or shutil.which("clang")


def _dense(fn: ca.Function) -> ca.Function:
    """fn with every output densified (generated code writes only the structural nonzeros)."""
    x = fn.sx_in() if fn.is_a("SXFunction") else fn.mx_in()
    y = fn.call(x)
    return ca.Function(fn.name(), x, [ca.densify(v) for v in y], fn.name_in(), fn.name_out())


def _library(fn: ca.Function, cc: str) -> Path:
    """The cached library of fn: named by a hash of fn, the CasADi version, compiler and flags."""
    key = hashlib.sha256("\n".join([fn.serialize(), ca.__version__, " ".join(CFLAGS), cc]).encode()).hexdigest()[:20]
    return cache_dir() / f"{fn.name()}_{key}.so"


def _build(fn: ca.Function) -> ctypes.CDLL:
    cc = _compiler()
    if cc is None:
        raise RuntimeError("no C compiler (cc, gcc or clang) on PATH")
    name = fn.name()
    lib = _library(fn, cc)
    folder = lib.parent
    if not lib.exists():
        folder.mkdir(parents=True, exist_ok=True)
        with tempfile.TemporaryDirectory(dir=folder) as tmp:
            cg = ca.CodeGenerator(f"{name}.c", {"with_header": False, "casadi_int": "long long int"})
            cg.add(fn)
            cg.generate(tmp + os.sep)
            src = Path(tmp) / f"{name}.c"
            src.write_text(src.read_text() + "#include <stdlib.h>\n"
                           + _LOOP.format(name=name, n_in=fn.n_in(), n_out=fn.n_out()))
            out = Path(tmp) / "lib.so"
            proc = subprocess.run([cc, *CFLAGS, "-o", str(out), str(src), "-lm"], capture_output=True, text=True,
                                  timeout=600)
            if proc.returncode != 0:
                raise RuntimeError(f"{cc} failed: {proc.stderr.strip()[:300]}")
            os.replace(out, lib)  # atomic: concurrent processes see the whole library or none
    return ctypes.CDLL(str(lib))


class _Compiled:
    def __init__(self, fn: ca.Function, cdll: ctypes.CDLL):
        self.fn = fn
        self.shapes_in = [fn.size_in(i) for i in range(fn.n_in())]
        self.shapes_out = [fn.size_out(i) for i in range(fn.n_out())]
        self._c = getattr(cdll, f"tot_batch_{fn.name()}")
        self._c.restype = ctypes.c_int
        self._c.argtypes = [ctypes.c_longlong, ctypes.c_void_p, ctypes.c_void_p, ctypes.c_void_p, ctypes.c_void_p]
        self.compiled = True

    def __call__(self, *args):
        K = len(args[0])
        ins = [np.ascontiguousarray(a, dtype=float).reshape(K, -1) for a in args]
        for a, (r, c) in zip(ins, self.shapes_in):
            if a.shape[1] != r * c:
                raise ValueError(f"{self.fn.name()}: input of {a.shape[1]} values per point, expected {r * c}")
        outs = [np.empty((K, c, r)) for r, c in self.shapes_out]  # column-major per point
        in_p = (ctypes.c_void_p * len(ins))(*[a.ctypes.data for a in ins])
        out_p = (ctypes.c_void_p * len(outs))(*[o.ctypes.data for o in outs])
        in_sz = (ctypes.c_longlong * len(ins))(*[a.shape[1] for a in ins])
        out_sz = (ctypes.c_longlong * len(outs))(*[r * c for r, c in self.shapes_out])
        if K and self._c(K, in_p, in_sz, out_p, out_sz) != 0:
            raise RuntimeError(f"{self.fn.name()}: compiled evaluation failed")
        return tuple(_shape(o, r, c) for o, (r, c) in zip(outs, self.shapes_out))


def _shape(o: np.ndarray, r: int, c: int) -> np.ndarray:
    """(K, c, r) column-major per point -> (K, r) for column vectors, else (K, r, c)."""
    return o[:, 0, :] if c == 1 else o.transpose(0, 2, 1)


class _Mapped:
    """The same interface on CasADi's virtual machine (fn.map), for when nothing compiles:
    numpy buffers passed to the map directly (Function.buffer), no DM conversion."""

    CHUNK = 4096

    def __init__(self, fn: ca.Function):
        self.fn = fn
        self.shapes_out = [fn.size_out(i) for i in range(fn.n_out())]
        self._maps: dict[int, tuple] = {}
        self._lock = threading.Lock()
        self.compiled = False

    def _map(self, K: int):
        if K not in self._maps:
            big = K * (self.fn.n_instructions() if self.fn.is_a("SXFunction") else 10**4) >= 10**6
            F = self.fn.map(K, "thread", 2) if big else self.fn.map(K)  # threads only where they pay
            try:
                buf, trigger = F.buffer()
            except Exception:  # noqa: BLE001 - older CasADi: DM in, DM out
                buf = trigger = None
            self._maps[K] = (F, buf, trigger)
        return self._maps[K]

    def __call__(self, *args):
        K = len(args[0])
        if K > self.CHUNK:  # bounded map sizes (each size is one map) and memory
            parts = [self(*(a[i:i + self.CHUNK] for a in args)) for i in range(0, K, self.CHUNK)]
            return tuple(np.concatenate(p) for p in zip(*parts))
        ins = [np.ascontiguousarray(a, dtype=float).reshape(K, -1) for a in args]
        with self._lock:
            F, buf, trigger = self._map(K)
            if buf is not None:  # (K, n) C order is the map's (n, K) column-major input
                outs = [np.empty((K, c, r)) for r, c in self.shapes_out]
                for i, a in enumerate(ins):
                    buf.set_arg(i, memoryview(a))
                for j, o in enumerate(outs):
                    buf.set_res(j, memoryview(o))
                trigger()
                return tuple(_shape(o, r, c) for o, (r, c) in zip(outs, self.shapes_out))
            res = F(*[a.T for a in ins])
        res = res if isinstance(res, (tuple, list)) else (res,)
        out = []
        for v, (r, c) in zip(res, self.shapes_out):
            a = np.asarray(v.full() if hasattr(v, "full") else v)  # (r, K c)
            out.append(a.T if c == 1 else a.reshape(r, K, c).transpose(1, 0, 2))
        return tuple(out)


def compile_enabled() -> bool:
    return os.environ.get("TOT_NO_COMPILE", "") in ("", "0")


COMPILE_WORK = 2e6  # points x instructions from which compiling (about 1 s, once) pays


class _Auto:
    """Compiled code where it is cached already or where the batch is large enough to pay for
    compiling it (once per machine); CasADi's VM for small batches of an uncompiled model (the
    test suite's tiny grids) and wherever compiling fails. Both give the same numbers."""

    def __init__(self, fn: ca.Function):
        self.dense = _dense(fn)
        self.work = self.dense.n_instructions() if self.dense.is_a("SXFunction") else 10**4
        self._vm: _Mapped | None = None
        self._c: _Compiled | None = None
        self._failed = not compile_enabled()
        self._looked = False

    @property
    def compiled(self) -> bool:
        return self._c is not None

    def _try(self, force: bool) -> None:
        if not force and self._looked:  # the cache was looked at once: compile only for a big batch now
            return
        cc = _compiler()  # (shutil.which: a dozen stat calls, not on every small batch)
        if cc is None:
            if force:
                raise RuntimeError("no C compiler")
            self._looked = True
            return
        if not force:
            self._looked = True
            if not _library(self.dense, cc).exists():
                return
        self._c = _load(self.dense)

    def __call__(self, *args):
        if self._c is None and not self._failed:
            big = len(args[0]) * self.work >= COMPILE_WORK
            try:
                self._try(force=big)
            except Exception as err:  # noqa: BLE001 - any failure: the uncompiled path, said once
                self._failed = True
                _warn(err)
            if self._c is None and big:
                self._failed = True
        if self._c is not None:
            return self._c(*args)
        if self._vm is None:
            self._vm = _Mapped(self.dense)
        return self._vm(*args)


def _warn(err: Exception) -> None:
    global _WARNED
    if not _WARNED:
        _WARNED = True
        warnings.warn(f"tot: compiled model evaluation unavailable ({type(err).__name__}: {err}); "
                      "using CasADi's virtual machine (slower)", RuntimeWarning, stacklevel=3)


def _load(dense: ca.Function) -> _Compiled:
    with _LOCK:
        key = dense.serialize()
        if key not in _LIBS:
            _LIBS[key] = _build(dense)
        return _Compiled(dense, _LIBS[key])


def batch_function(fn: ca.Function, compiled: bool | None = None):
    """``fn`` as a batch evaluator: ``compiled=True`` compiled (raises if it cannot be),
    ``False`` CasADi's VM, ``None`` (default) automatic (see :class:`_Auto`)."""
    if compiled is True:
        return _load(_dense(fn))
    if compiled is False:
        return _Mapped(_dense(fn))
    return _Auto(fn)
