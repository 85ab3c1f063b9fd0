"""flexid from Python: a thin ctypes layer over the shared library libflexid.so with numpy
arrays, for lab scripts and notebooks.

    import numpy as np, flexid
    arm = flexid.Arm()                          # the built-in reference arm
    arm["jtip"] = 0.02
    f, fam = arm.frequencies([[0, 60, 60], [0, 90, 0]], unit="Hz")
    peaks = flexid.Peaks(arm.njoints)
    peaks.add("c1", [0, 56.27, 62.2], 2.22, family="t", locks=(2, 3))
    result = flexid.fit(arm, peaks, free=("k", "m"))
    print(result.values, result.stderr, result.rms)

The library is found through $FLEXID_LIB, then beside this module (an install puts both under
one prefix, a checkout has build/), then the system's library path. Errors raise flexid.Error
with the library's message. Angles are in degrees, frequencies in the model's normalized unit
unless unit= says "Hz" or "rad/s".
"""

import ctypes
import ctypes.util
import os

import numpy as np

__all__ = ["Arm", "Peaks", "FitResult", "fit", "Error", "version"]


class Error(Exception):
    """A failure reported by the library, with its message."""


def _find_library():
    here = os.path.dirname(os.path.abspath(__file__))
    candidates = [os.environ.get("FLEXID_LIB"),
                  os.path.join(here, "..", "..", "libflexid.so.0"),   # PREFIX/lib/python3/dist-packages
                  os.path.join(here, "..", "build", "libflexid.so.0"),  # a checkout
                  ctypes.util.find_library("flexid"), "libflexid.so.0"]
    for path in candidates:
        if not path:
            continue
        if os.sep in path and not os.path.exists(path):
            continue
        try:
            return ctypes.CDLL(path)
        except OSError:
            continue
    raise Error("libflexid.so not found: build it (make) or set FLEXID_LIB")


_lib = _find_library()
_P = ctypes.c_void_p
_D = ctypes.c_double
_I = ctypes.c_int
_S = ctypes.c_char_p
_DP = ctypes.POINTER(ctypes.c_double)
_IP = ctypes.POINTER(ctypes.c_int)

MAX_COORDS = 64
_UNITS = {"norm": 0, "hz": 1, "rad/s": 2}


class _Peak(ctypes.Structure):
    _fields_ = [("freq", _D), ("unit", _I), ("sigma", _D), ("family", ctypes.c_char), ("pin", _I), ("line", _I)]


# These mirror ident.h's structures field for field (the library writes whole structures).
class _Param(ctypes.Structure):
    _fields_ = [("name", _S), ("index", _I), ("initial", _D), ("lower", _D), ("upper", _D), ("log_scale", _I),
                ("value", _D), ("se", _D), ("rel_se", _D), ("ci_low", _D), ("ci_high", _D), ("profiled", _I),
                ("ci_open", _I), ("determined", _I)]


class _Summary(ctypes.Structure):
    _fields_ = [("cost", _D), ("rms", _D), ("paired", _I), ("unpaired", _I), ("ignored", _I), ("evaluations", _I),
                ("missed", _I)]


class _FitSummary(ctypes.Structure):
    _fields_ = [("before", _Summary), ("after", _Summary), ("evaluations", _I), ("objective_calls", _I),
                ("starts", _I), ("unconverged", _I), ("stopped", _I), ("nlopt_status", _I), ("best_start", _I),
                ("rank", _I), ("dof", _I), ("has_sigma", _I), ("chi2", _D), ("chi2_p", _D), ("scale", _D),
                ("t_quantile", _D), ("outliers", _I), ("config_outliers", _I), ("aicc", _D), ("bic", _D),
                ("chi2_inliers", _D), ("chi2_inliers_p", _D), ("dof_inliers", _I)]


class _Residual(ctypes.Structure):
    _fields_ = [("predicted", _D), ("mode", _I), ("family", _I), ("label", _I), ("rel", _D), ("z", _D),
                ("flags", ctypes.c_uint)]


def _declare(name, restype, *argtypes):
    f = getattr(_lib, name)
    f.restype = restype
    f.argtypes = list(argtypes)
    return f


_version = _declare("flex_version", _S)
_arm_new = _declare("flex_arm_new", _P)
_arm_free = _declare("flex_arm_free", None, _P)
_arm_copy = _declare("flex_arm_copy", _P, _P)
_arm_read = _declare("flex_arm_read", _I, _P, _S, ctypes.c_size_t, _S)
_arm_read_reference = _declare("flex_arm_read_reference", _I, _P)
_arm_errmsg = _declare("flex_arm_errmsg", _S, _P)
_arm_set = _declare("flex_arm_set", _I, _P, _S, _D)
_arm_get = _declare("flex_arm_get", _I, _P, _S, _DP)
_arm_nparams = _declare("flex_arm_nparams", _I, _P)
_arm_param_name = _declare("flex_arm_param_name", _S, _P, _I)
_arm_njoints = _declare("flex_arm_njoints", _I, _P)
_arm_omega = _declare("flex_arm_omega", _D, _P)
_ws_new = _declare("flex_ws_new", _P, _P)
_ws_free = _declare("flex_ws_free", None, _P)
_ws_errmsg = _declare("flex_ws_errmsg", _S, _P)
_ws_set_locks = _declare("flex_ws_set_locks", _I, _P, ctypes.c_uint)
_eval_many = _declare("flex_eval_many", _I, _P, _I, _DP, _I, _DP, _IP, _IP, _IP)
_data_new = _declare("ident_data_new", _P, _I)
_data_free = _declare("ident_data_free", None, _P)
_data_errmsg = _declare("ident_data_errmsg", _S, _P)
_data_add_config = _declare("ident_data_add_config", _I, _P, _S, _DP, ctypes.c_uint, _I, _IP)
_data_add_peak = _declare("ident_data_add_peak", _I, _P, _I, ctypes.POINTER(_Peak))
_data_find_config = _declare("ident_data_find_config", _I, _P, _S)
_data_npeaks = _declare("ident_data_npeaks", _I, _P)
_fit_new = _declare("ident_fit_new", _P, _P, _P)
_fit_free = _declare("ident_fit_free", None, _P)
_fit_errmsg = _declare("ident_fit_errmsg", _S, _P)
_fit_add_free = _declare("ident_fit_add_free", _I, _P, _S)
_fit_set_bounds = _declare("ident_fit_set_bounds", _I, _P, _S, _D, _D)
_fit_set_starts = _declare("ident_fit_set_starts", _I, _P, _I)
_fit_set_seed = _declare("ident_fit_set_seed", _I, _P, ctypes.c_ulong)
_fit_set_threads = _declare("ident_fit_set_threads", _I, _P, _I)
_fit_set_algorithm = _declare("ident_fit_set_algorithm", _I, _P, _S)
_fit_run = _declare("ident_fit_run", _I, _P)
_fit_nfree = _declare("ident_fit_nfree", _I, _P)
_fit_param = _declare("ident_fit_param", _I, _P, _I, ctypes.POINTER(_Param))
_fit_summary = _declare("ident_fit_get_summary", _I, _P, ctypes.POINTER(_FitSummary))
_fit_arm = _declare("ident_fit_arm", _P, _P)
_fit_residuals = _declare("ident_fit_residuals", ctypes.POINTER(_Residual), _P, _I)


def version():
    """The library's version string."""
    return _version().decode()


def _unit(name):
    try:
        return _UNITS[name.lower()]
    except KeyError:
        raise Error(f"unit {name!r}: expected norm, Hz or rad/s") from None


def _locks(joints):
    mask = 0
    for j in joints or ():
        mask |= 1 << (int(j) - 1)
    return mask


class Arm:
    """An arm: the built-in reference arm, a description file, or description text."""

    def __init__(self, path=None, text=None, _handle=None):
        if _handle is not None:
            self._h = _handle
            return
        self._h = _arm_new()
        if not self._h:
            raise Error("out of memory")
        if path is not None:
            with open(path, "rb") as f:
                text, source = f.read(), path
        elif text is not None:
            text, source = text.encode() if isinstance(text, str) else text, "<text>"
        if text is None:
            st = _arm_read_reference(self._h)
        else:
            st = _arm_read(self._h, text, len(text), source.encode())
        if st:
            msg = _arm_errmsg(self._h).decode()
            _arm_free(self._h)
            self._h = None
            raise Error(msg)

    def __del__(self):
        if getattr(self, "_h", None):
            _arm_free(self._h)
            self._h = None

    def copy(self):
        return Arm(_handle=_arm_copy(self._h))

    @property
    def njoints(self):
        return _arm_njoints(self._h)

    @property
    def omega(self):
        """rad/s per normalized frequency unit."""
        return _arm_omega(self._h)

    @property
    def params(self):
        """The named parameters and their values."""
        return {_arm_param_name(self._h, i).decode(): self[_arm_param_name(self._h, i).decode()]
                for i in range(_arm_nparams(self._h))}

    def __getitem__(self, name):
        v = ctypes.c_double()
        if _arm_get(self._h, name.encode(), ctypes.byref(v)):
            raise Error(f"unknown parameter {name!r}")
        return v.value

    def __setitem__(self, name, value):
        if _arm_set(self._h, name.encode(), float(value)):
            raise Error(_arm_errmsg(self._h).decode())

    def frequencies(self, configs_deg, locks=(), unit="norm"):
        """Natural frequencies at many configurations (rows of joint angles, degrees).

        Returns (freq, family): arrays of shape (n, modes), ascending per row, rigid modes 0,
        an unstable mode negative (minus its growth rate), NaN (and '') past a row's modes;
        family holds 't' or 'r'."""
        th = np.ascontiguousarray(np.atleast_2d(np.asarray(configs_deg, dtype=float)) * (np.pi / 180))
        n, nj = th.shape
        if nj != self.njoints:
            raise Error(f"{nj} angles per configuration for a {self.njoints}-joint arm")
        ws = _ws_new(self._h)
        if not ws:
            raise Error("out of memory")
        try:
            if _ws_set_locks(ws, _locks(locks)):
                raise Error(_ws_errmsg(ws).decode())
            freq = np.empty((n, MAX_COORDS))
            fam = np.zeros((n, MAX_COORDS), dtype=np.intc)
            nm = np.zeros(n, dtype=np.intc)
            failed = ctypes.c_int()
            if _eval_many(ws, n, th.ctypes.data_as(_DP), MAX_COORDS, freq.ctypes.data_as(_DP),
                          fam.ctypes.data_as(_IP), nm.ctypes.data_as(_IP), ctypes.byref(failed)):
                raise Error(f"configuration {failed.value}: {_ws_errmsg(ws).decode()}")
        finally:
            _ws_free(ws)
        width = int(nm.max()) if n else 0
        factor = {0: 1.0, 1: self.omega / (2 * np.pi), 2: self.omega}[_unit(unit)]
        out = np.full((n, width), np.nan)
        families = np.full((n, width), "", dtype="<U1")
        for i in range(n):
            out[i, :nm[i]] = freq[i, :nm[i]] * factor
            families[i, :nm[i]] = [chr(c) for c in fam[i, :nm[i]]]
        return out, families


class Peaks:
    """Measured peaks grouped by configuration (the data of a fit), built row by row."""

    def __init__(self, njoints=3):
        self._h = _data_new(int(njoints))
        if not self._h:
            raise Error("njoints from 1 to 16")
        self.njoints = int(njoints)

    def __del__(self):
        if getattr(self, "_h", None):
            _data_free(self._h)
            self._h = None

    def __len__(self):
        return _data_npeaks(self._h)

    def add(self, config, angles_deg, freq, family="t", sigma=0.0, locks=(), unit="norm", mode=0):
        """One peak of configuration `config` (a new id needs its angles; later rows repeat them)."""
        cid = str(config).encode()
        c = _data_find_config(self._h, cid)
        if c < 0:
            deg = (ctypes.c_double * self.njoints)(*[float(a) for a in angles_deg])
            index = ctypes.c_int()
            if _data_add_config(self._h, cid, deg, _locks(locks), 0, ctypes.byref(index)):
                raise Error(_data_errmsg(self._h).decode())
            c = index.value
        p = _Peak(float(freq), _unit(unit), float(sigma), (family or "").encode()[:1] or b"\0", int(mode), 0)
        if _data_add_peak(self._h, c, ctypes.byref(p)):
            raise Error(_data_errmsg(self._h).decode())


class FitResult:
    """values, stderr and interval (95%, dicts by name), rms (relative), residuals (relative, per
    peak in the order added; NaN where unpaired), unpaired (count), dof, scale, arm (the fitted
    Arm)."""

    def __init__(self, fit_handle, npeaks):
        s = _FitSummary()
        _fit_summary(fit_handle, ctypes.byref(s))
        self.values, self.stderr, self.interval = {}, {}, {}
        for j in range(_fit_nfree(fit_handle)):
            p = _Param()
            _fit_param(fit_handle, j, ctypes.byref(p))
            self.values[p.name.decode()] = p.value
            self.stderr[p.name.decode()] = p.se
            self.interval[p.name.decode()] = (p.ci_low, p.ci_high)
        self.rms = s.after.rms
        self.rms_before = s.before.rms
        self.unpaired = s.after.unpaired
        self.evaluations = s.evaluations
        self.dof = s.dof
        self.scale = s.scale
        res = _fit_residuals(fit_handle, 1)
        self.residuals = np.array([res[k].rel if res[k].mode else np.nan for k in range(npeaks)])
        self.modes = np.array([res[k].mode for k in range(npeaks)], dtype=int)
        self.arm = Arm(_handle=_arm_copy(_fit_arm(fit_handle)))


def fit(arm, peaks, free=("k", "kt", "m", "jtip"), starts=0, seed=1, bounds=None, algorithm=None, threads=0):
    """Fit the free parameters of arm to the peaks; returns a FitResult. bounds: {name: (lo, hi)};
    starts 0 is the library's default multi-start (8 per free parameter, at least 32)."""
    f = _fit_new(arm._h, peaks._h)
    if not f:
        raise Error("the peaks' joint count differs from the arm's")
    try:
        def ok(status):
            if status:
                raise Error(_fit_errmsg(f).decode())
        for name in free:
            ok(_fit_add_free(f, name.encode()))
        for name, (lo, hi) in (bounds or {}).items():
            ok(_fit_set_bounds(f, name.encode(), float(lo), float(hi)))
        if algorithm:
            ok(_fit_set_algorithm(f, algorithm.encode()))
        ok(_fit_set_starts(f, int(starts)))
        ok(_fit_set_seed(f, int(seed)))
        ok(_fit_set_threads(f, int(threads)))
        ok(_fit_run(f))
        return FitResult(f, len(peaks))
    finally:
        _fit_free(f)
