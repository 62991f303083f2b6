"""Cut the step Function's straight-line algorithm into pieces that compile in parallel.

gcc's time on one generated function grows faster than its length (register allocation on a
few thousand live temporaries is most of it), and one function compiles on one core. So the
SX algorithm is replayed instruction by instruction and cut into consecutive pieces of about
``size`` instructions, each its own SX Function. A value computed in one piece and read in a
later one passes through a *link* vector: piece k writes its segment of the link, every later
piece reads the link as one more input. Inputs and constants are re-read where they are used,
never linked; all outputs are written by the last piece.

Every piece performs the same operations on the same operands in the same order as the
original, so the composition gives the original's results bit for bit.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca

from itasc_spec.errors import GeneratorError

_FREE = (ca.OP_INPUT, ca.OP_CONST)  # re-materialised in each piece that reads them


class PartitionError(GeneratorError):
    """The Function holds an instruction this module cannot replay (a call, a free variable)."""


@dataclass(frozen=True)
class Piece:
    """One piece: ``function(*inputs of f, link) → link[offset : offset + size]``; the last
    piece returns the outputs of f instead (``size`` 0)."""

    function: ca.Function
    offset: int
    size: int


@dataclass(frozen=True)
class Partition:
    pieces: tuple[Piece, ...]
    n_link: int  # length of the link vector


@dataclass(frozen=True)
class _Instruction:
    op: int
    reads: tuple[int, ...]  # defining instruction of each operand (OP_INPUT: none)
    where: tuple[int, ...]  # OP_INPUT: (input, nz); OP_OUTPUT: (output, nz); else ()
    constant: float


def _instructions(f: ca.Function) -> list[_Instruction]:
    """The algorithm of ``f`` with work-vector slots resolved to defining instructions."""
    if f.has_free():
        raise PartitionError(f"Function {f.name()} has free variables")
    defined: dict[int, int] = {}  # work slot → instruction that last wrote it
    out: list[_Instruction] = []
    for k in range(f.n_instructions()):
        op = f.instruction_id(k)
        args = [int(i) for i in f.instruction_input(k)]
        res = [int(i) for i in f.instruction_output(k)]
        if op == ca.OP_INPUT:
            out.append(_Instruction(op, (), (args[0], args[1]), 0.0))
        elif op == ca.OP_OUTPUT:
            out.append(_Instruction(op, (defined[args[0]],), (res[0], res[1]), 0.0))
        elif op == ca.OP_CONST:
            out.append(_Instruction(op, (), (), float(f.instruction_constant(k))))
        elif len(args) in (1, 2) and len(res) == 1:
            out.append(_Instruction(op, tuple(defined[i] for i in args), (), 0.0))
        else:
            raise PartitionError(f"instruction {k} of {f.name()} (op {op}) cannot be replayed")
        if op != ca.OP_OUTPUT:
            defined[res[0]] = k
    return out


def _cuts(code: list[_Instruction], count: int) -> list[int]:
    """Piece boundaries: each within ±10 % of an equal split where the fewest values are live
    across it (so the link stays short)."""
    n = len(code)
    change = [0] * (n + 1)  # a value defined at v and last read at k is live across cuts v+1 … k
    last: dict[int, int] = {}
    for k, ins in enumerate(code):
        for v in ins.reads:
            if code[v].op not in _FREE:  # outputs are written by the last piece
                last[v] = n - 1 if ins.op == ca.OP_OUTPUT else k
    for v, k in last.items():
        change[v + 1] += 1
        change[k + 1 if k + 1 <= n else n] -= 1
    live, running = [], 0
    for c in change:
        running += c
        live.append(running)
    window = n // (10 * count)
    cuts = [0]
    for p in range(1, count):
        target = round(n * p / count)
        lo, hi = max(cuts[-1] + 1, target - window), min(n - 1, target + window)
        cuts.append(min(range(lo, hi + 1), key=lambda k: (live[k], abs(k - target))))
    return [*cuts, n]


def partition(f: ca.Function, size: int) -> Partition:
    """``f`` (an SX Function, dense in and out) as pieces of about ``size`` instructions."""
    code = _instructions(f)
    n = len(code)
    count = max(1, round(n / size)) if size > 0 else 1
    bounds = _cuts(code, count)
    piece_of = [0] * n
    for p in range(count):
        for k in range(bounds[p], bounds[p + 1]):
            piece_of[k] = count - 1 if code[k].op == ca.OP_OUTPUT else p
    linked = sorted(
        {
            v
            for k, ins in enumerate(code)
            for v in ins.reads
            if code[v].op not in _FREE and piece_of[v] < piece_of[k]
        }
    )
    slot = {v: i for i, v in enumerate(linked)}
    inputs = [ca.SX.sym(f.name_in(i), f.sparsity_in(i)) for i in range(f.n_in())]
    link = ca.SX.sym("link", len(linked))
    names_in = [*f.name_in(), "link"]
    pieces: list[Piece] = []
    offset = 0
    for p in range(count):
        local: dict[int, ca.SX] = {}
        outputs = [[ca.SX(0)] * f.nnz_out(i) for i in range(f.n_out())]

        def value(v: int, p: int = p, local: dict[int, ca.SX] = local) -> ca.SX:
            ins = code[v]
            if ins.op == ca.OP_INPUT:
                return inputs[ins.where[0]].nz[ins.where[1]]
            if ins.op == ca.OP_CONST:
                return ca.SX(ins.constant)
            return local[v] if piece_of[v] == p else link[slot[v]]

        for k in range(n):
            ins = code[k]
            if piece_of[k] != p or ins.op in _FREE:
                continue
            if ins.op == ca.OP_OUTPUT:
                outputs[ins.where[0]][ins.where[1]] = value(ins.reads[0])
            elif len(ins.reads) == 1:
                local[k] = ca.SX.unary(ins.op, value(ins.reads[0]))
            else:
                local[k] = ca.SX.binary(ins.op, value(ins.reads[0]), value(ins.reads[1]))
        name = f"{f.name()}_piece{p}"
        if p < count - 1:
            mine = [v for v in linked if piece_of[v] == p]
            out = ca.vertcat(*[local[v] for v in mine]) if mine else ca.SX(0, 1)
            g = ca.Function(name, [*inputs, link], [out], names_in, ["link_out"])
            pieces.append(Piece(g, offset, len(mine)))
            offset += len(mine)
        else:
            outs = [
                ca.reshape(ca.vertcat(*nz), f.size1_out(i), f.size2_out(i))
                if nz
                else ca.SX.zeros(f.size1_out(i), f.size2_out(i))
                for i, nz in enumerate(outputs)
            ]
            g = ca.Function(name, [*inputs, link], outs, names_in, list(f.name_out()))
            pieces.append(Piece(g, offset, 0))
    return Partition(tuple(pieces), len(linked))
