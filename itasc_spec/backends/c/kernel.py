"""The CasADi-generated kernel of a step Function, reduced to plain embedded C99.

CasADi's code generator emits, besides the evaluation function, reference counting, sparsity
tables (``static const``), name tables, export macros and null checks on every argument. The
capsule needs only the straight-line evaluation, so this module asks CasADi for the code,
keeps the body of the one evaluation function with its scalar helpers written out inline, and
checks that what is left uses nothing but ``<math.h>``. Anything unexpected is an error, never
passed through.
"""

from __future__ import annotations

import dataclasses
import re
from dataclasses import dataclass

import casadi as ca

from itasc_spec.backends.c.config import part_macro
from itasc_spec.backends.c.partition import partition
from itasc_spec.errors import GeneratorError


class KernelError(GeneratorError):
    """CasADi emitted something the embedded rules do not allow (or this module does not know)."""


# CasADi's scalar helpers that an SX Function may call, written out where they are called as
# the same operations (so the compiler sees them inline; a call would also clobber every live
# floating-point register): x*x, the math functions, sign's comparisons, and fmax and fmin as
# the macros ITASC_FMAX and ITASC_FMIN (MIN_MAX_MACROS: x86's libm has calls for them, ARM's
# FPUs instructions). Their operands are work variables or literals, never expressions.
_OPERAND = r"(a\d+|[-+]?[\d.]+(?:[eE][-+]?\d+)?)"


_AUX: dict[str, tuple[re.Pattern[str], str]] = {
    "casadi_sq": (re.compile(rf"\bcasadi_sq\({_OPERAND}\)"), r"(\1*\1)"),
    "casadi_fabs": (re.compile(rf"\bcasadi_fabs\({_OPERAND}\)"), r"fabs(\1)"),
    "casadi_sign": (
        re.compile(rf"\bcasadi_sign\({_OPERAND}\)"),
        r"(\1<0.0?-1.0:(\1>0.0?1.0:\1))",
    ),
    "casadi_fmax": (re.compile(rf"\bcasadi_fmax\({_OPERAND},{_OPERAND}\)"), r"ITASC_FMAX(\1,\2)"),
    "casadi_fmin": (re.compile(rf"\bcasadi_fmin\({_OPERAND},{_OPERAND}\)"), r"ITASC_FMIN(\1,\2)"),
}
# The definitions NAME.c gives ITASC_FMAX and ITASC_FMIN (ITASC_FMAXF, ITASC_FMINF in float):
# on ARM and AArch64 the C functions, which the compiler emits as one instruction where the FPU
# has it (vmaxnm, fmaxnm); elsewhere a conditional with glibc's result, x if x >= y (x <= y)
# or y is NaN, else y (the CasADi Function's values bit for bit), where x86 would call libm.
MIN_MAX_MACROS = """\
/* the kernels' fmax and fmin: on ARM the C functions (one instruction where the FPU has it),
 * elsewhere glibc's result without a call (x if x >= y, resp. x <= y, or y is NaN; else y) */
#ifndef ITASC_FMAX{f}
#if defined(__arm__) || defined(__aarch64__)
#define ITASC_FMAX{f}(x, y) fmax{f_lower}(x, y)
#define ITASC_FMIN{f}(x, y) fmin{f_lower}(x, y)
#else
#define ITASC_FMAX{f}(x, y) ((x) >= (y) || (y) != (y) ? (x) : (y))
#define ITASC_FMIN{f}(x, y) ((x) <= (y) || (y) != (y) ? (x) : (y))
#endif
#endif
"""


def min_max_macros(real: str) -> str:
    """The C definitions of the kernel's fmax and fmin macros for numbers of type ``real``
    (at the head of every kernel's source; defined once per translation unit)."""
    f = "F" if real == "float" else ""
    return MIN_MAX_MACROS.format(f=f, f_lower=f.lower())


# What a kernel body may name besides its locals aNNN, arg, res, iw and w.
_MATH = {
    "sin", "cos", "tan", "asin", "acos", "atan", "atan2", "sinh", "cosh", "tanh", "asinh",
    "acosh", "atanh", "exp", "log", "log1p", "expm1", "sqrt", "pow", "fabs", "floor", "ceil",
    "fmod", "fmin", "fmax", "erf", "hypot", "copysign", "remainder", "trunc", "round",
}  # fmt: skip
_KEYWORDS = {"double", "float", "int", "return", "if", "else"}
# A floating-point literal as CasADi writes it (1., 2.5e-01, 1e+20), not inside a name.
_LITERAL = re.compile(r"(?<![\w.])(\d+\.\d*(?:[eE][+-]?\d+)?|\d+[eE][+-]?\d+)(?![\w.])")
_ANY_LITERAL = re.compile(r"(?<![\w.])(\d+\.\d*(?:[eE][+-]?\d+)?|\d+[eE][+-]?\d+)f?(?![\w.])")
_CALL = re.compile(r"\b(" + "|".join(sorted(_MATH)) + r")\(")

_SIGNATURE = (
    "static int casadi_f0(const casadi_real** arg, casadi_real** res, casadi_int* iw, "
    "casadi_real* w, int mem) {\n"
)
_WORK = re.compile(r"if \(sz_(arg|res|iw|w)\) \*sz_\1 = (\d+);")
_ARG_NULL_CHECK = re.compile(r"arg\[(\d+)\]\? arg\[\1\]\[(\d+)\] : 0")
_RES_NULL_CHECK = re.compile(r"if \(res\[(\d+)\]!=0\) res\[\1\]")
# CasADi's if_else and logic on doubles as truth values, made explicit (clang's -Wconversion
# rejects a double as a condition): the same values, NaN included (NaN != 0 is true).
_DOUBLE_CONDITION = re.compile(r"\((a\d+)\?")
_DOUBLE_NOT = re.compile(r"\(!(a\d+)\)")
_DOUBLE_LOGIC = re.compile(r"\((a\d+)(&&|\|\|)(a\d+)\)")


@dataclass(frozen=True)
class Kernel:
    """C99 source of ``int PREFIX_kernel(arg, res, iw, w)`` and its work sizes.

    A kernel of more than one piece (:mod:`partition`) is a dispatcher calling
    ``PREFIX_k0_kernel`` … in turn, with the link between them in ``w[0 .. n_link)``. Piece k
    is guarded by ``#if !defined(PREFIX_PART) || PREFIX_PART == k`` and the dispatcher is in
    part 0, so ``NAME.c`` compiles either as one unit or as ``parts`` units in parallel.
    """

    function: str  # the kernel's C name
    source: str  # the kernel's prototype and definition (the dispatcher's and its pieces')
    sz_arg: int
    sz_res: int
    sz_iw: int  # as the generated code reports them (SX code keeps its scalars in locals)
    sz_w: int
    casadi_version: str
    n_instructions: int  # of the step Function (before partitioning)
    signature: str  # CasADi's one-line description of the Function
    parts: int = 1  # translation units NAME.c is built from (the pieces of the kernel)
    n_link: int = 0  # doubles passed between pieces
    part_macro: str = ""  # PREFIX_PART: selects the unit to compile ("" for one part)
    real: str = "double"  # the C type of its numbers (float: float literals and functions)


def dense(f: ca.Function) -> ca.Function:
    """``f`` itself if all its inputs and outputs are dense, else a densifying SX wrapper."""
    dense_in = all(f.sparsity_in(i).is_dense() for i in range(f.n_in()))
    dense_out = all(f.sparsity_out(i).is_dense() for i in range(f.n_out()))
    if dense_in and dense_out:
        return f
    ins = [ca.SX.sym(f.name_in(i), f.size1_in(i), f.size2_in(i)) for i in range(f.n_in())]
    outs = [ca.densify(o) for o in f.call(ins)]
    return ca.Function(f.name(), ins, outs, f.name_in(), f.name_out(), {"cse": True})


def generate_kernel(
    f: ca.Function, prefix: str, piece_size: int = 0, real: str = "double"
) -> Kernel:
    """CasADi C code of the SX Function ``f`` as ``PREFIX_kernel``: one function, or, if
    ``piece_size`` > 0 and ``f`` has more than 1.5 × that many instructions, pieces of about
    ``piece_size`` instructions behind a dispatcher (see :class:`Kernel`). ``real`` is the C
    type of its numbers: ``double``, or ``float`` with float literals and math functions."""
    if not f.is_a("SXFunction"):
        raise KernelError(f"the step Function must be an SX Function, got {f.class_name()}")
    if real not in ("double", "float"):
        raise KernelError(f"unknown real type {real!r}")
    f = dense(f)
    if piece_size <= 0 or f.n_instructions() <= 1.5 * piece_size:
        one = _single(f, prefix, real)
        return dataclasses.replace(one, source=min_max_macros(real) + one.source)
    split = partition(f, piece_size)
    pieces = [_single(pc.function, f"{prefix}_k{k}", real) for k, pc in enumerate(split.pieces)]
    macro = part_macro(prefix)
    guard = f"#if !defined({macro}) || {macro} == {{k}}\n"
    sources = [guard.format(k=k) + code.source + "#endif\n" for k, code in enumerate(pieces)]
    fn = f"{prefix}_kernel"
    params = f"const {real} *const *arg, {real} *const *res, int *iw, {real} *w"
    link = ", ".join([f"arg[{i}]" for i in range(f.n_in())] + ["w"])
    body = [f"    const {real} *const a[{f.n_in() + 1}] = {{{link}}};\n"]
    for k, pc in enumerate(split.pieces[:-1]):
        body.append(f"    {real} *const r{k}[1] = {{w + {pc.offset}}};\n")
    for k, code in enumerate(pieces):
        res = f"r{k}" if k < len(pieces) - 1 else "res"
        call = f"{code.function}(a, {res}, iw, w + {split.n_link})"
        body.append(f"    return {call};\n" if res == "res" else f"    (void){call};\n")
    protos = "".join(f"int {code.function}({params});\n" for code in pieces)
    dispatcher = (
        guard.format(k=0)
        + protos
        + f"int {fn}({params});\nint {fn}({params}) {{\n"
        + "".join(body)
        + "}\n#endif\n"
    )
    return Kernel(
        fn,
        "\n".join([min_max_macros(real), *sources, dispatcher]),
        f.n_in(),
        f.n_out(),
        max(code.sz_iw for code in pieces),
        split.n_link + max(code.sz_w for code in pieces),
        pieces[0].casadi_version,
        f.n_instructions(),
        _signature(f),
        len(pieces),
        split.n_link,
        macro,
        real,
    )


FLT_MAX = "3.40282347e+38"  # the largest finite float


def _float_literal(match: re.Match[str]) -> str:
    """A literal as a float literal; one beyond the float range (the model's DBL_MAX: "no
    bound", or the finiteness test |x| <= DBL_MAX) becomes the largest finite float, its role
    in single precision."""
    text = match.group(1)
    return (FLT_MAX if float(text) > 3.4028234663852886e38 else text) + "f"


def to_float(body: str) -> str:
    """A CasADi kernel body in double (``double`` locals, literals, math functions) → in float:
    ``float`` locals, float literals (``2.5e-01f``) and the float functions (``sinf``)."""
    body = re.sub(r"\bdouble\b", "float", body)
    body = _LITERAL.sub(_float_literal, body)
    body = re.sub(r"\b(ITASC_FM(?:AX|IN))\(", r"\1F(", body)
    return _CALL.sub(r"\1f(", body)


def _single(f: ca.Function, prefix: str, real: str = "double") -> Kernel:
    """CasADi C code of the SX Function ``f`` (dense in and out) as one ``PREFIX_kernel``."""
    cg = ca.CodeGenerator(
        f"{prefix}_casadi",
        {"casadi_real": "double", "casadi_int": "int", "with_header": False, "with_mem": False},
    )
    cg.add(f)
    text = cg.dump()
    start = text.find(_SIGNATURE)
    if start < 0 or text.count(_SIGNATURE) != 1:
        raise KernelError("CasADi's evaluation function casadi_f0 not found once in its output")
    comment_start = text.rfind("/*", 0, start)
    signature = text[comment_start + 2 : text.find("*/", comment_start)].strip()
    end = text.find("\n}\n", start)
    body = text[start + len(_SIGNATURE) : end + 1]
    body = body.replace("casadi_real", "double").replace("casadi_int", "int")
    body = _ARG_NULL_CHECK.sub(r"arg[\1][\2]", body)  # the capsule never passes null pointers
    body = _RES_NULL_CHECK.sub(r"res[\1]", body)
    body = _DOUBLE_CONDITION.sub(r"(\1!=0.0?", body)
    body = _DOUBLE_NOT.sub(r"(\1==0.0)", body)
    body = _DOUBLE_LOGIC.sub(r"(\1!=0.0\2\3!=0.0)", body)
    for name, (pattern, replacement) in _AUX.items():
        body = pattern.sub(replacement, body)
        if f"{name}(" in body:
            raise KernelError(f"CasADi's {name} called on an operand this module cannot read")
    if real == "float":
        body = to_float(body)
    _check_body(body, real)
    if not body.rstrip().endswith("return 0;"):
        raise KernelError("the kernel body does not end with 'return 0;'")
    head, _, _ = body.rstrip().rpartition("return 0;")
    body = f"{head}(void)iw;\n  (void)w;\n  return 0;\n"
    work = {k: int(v) for k, v in _WORK.findall(text)}
    if set(work) != {"arg", "res", "iw", "w"}:
        raise KernelError("the work sizes were not found in CasADi's output")
    if work["arg"] != f.n_in() or work["res"] != f.n_out():
        raise KernelError(f"unexpected arg/res work sizes {work} for {f.n_in()}/{f.n_out()}")
    fn = f"{prefix}_kernel"
    params = f"const {real} *const *arg, {real} *const *res, int *iw, {real} *w"
    source = f"int {fn}({params});\n" + f"int {fn}({params}) {{\n{body}}}\n"
    version = ca.CasadiMeta.version()
    return Kernel(
        fn,
        source,
        work["arg"],
        work["res"],
        work["iw"],
        work["w"],
        version,
        f.n_instructions(),
        signature,
        real=real,
    )


def _signature(f: ca.Function) -> str:
    """``name:(inputs)->(outputs)``, as CasADi's code generator describes ``f``."""
    return str(f).removesuffix(f" {f.class_name()}")


def _check_body(body: str, real: str = "double") -> None:
    math = {f"{n}f" for n in _MATH} if real == "float" else _MATH
    macros = {"ITASC_FMAXF", "ITASC_FMINF"} if real == "float" else {"ITASC_FMAX", "ITASC_FMIN"}
    allowed = math | macros | _KEYWORDS | {"arg", "res", "iw", "w", "mem"}
    names = set(re.findall(r"\b[A-Za-z_]\w*", _ANY_LITERAL.sub("0", body)))
    unknown = sorted(n for n in names if n not in allowed and not re.fullmatch(r"a\d+", n))
    if unknown:
        raise KernelError(f"the CasADi kernel uses names outside <math.h>: {unknown[:10]}")
    if re.search(r"\bmem\b", body):
        raise KernelError("the CasADi kernel uses its memory argument (a call to a sub-Function?)")
    if re.search(r"arg\[\d+\](?!\[\d+\])", body) or re.search(r"res\[\d+\](?!\[\d+\]=)", body):
        raise KernelError("the CasADi kernel accesses arg/res other than element-wise")
    if real == "float" and (re.search(r"\bdouble\b", body) or _LITERAL.search(body)):
        raise KernelError("the float kernel still holds a double or a literal without suffix")
