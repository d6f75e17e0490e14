"""Size, stack and precision report of the Cortex-M4F build (embedded/Makefile `report`).

Usage: python3 -m embedded.report --build DIR [--cross arm-none-eabi-] [--json FILE]   (from the repository root)
       python3 embedded/report.py ...   (from anywhere; both need binutils and the sepahrs package, for the
       model's kernel names)
Reads DIR/{sepahrs,sepahrs_filter_float,sepahrs_paper_float}.{o,su}, DIR/state_size.o, DIR/minimal_orthogonal.elf
(sizes; the default estimator only: the estimator's kernels built with SEPAHRS_ONLY_*,
DIR/only/sepahrs_filter_default.o), DIR/all_functions.elf (the same program with the whole library,
keeping every public function: the call graph) and DIR/paper_orthogonal.elf (the generated 9D orthogonal update
called alone); prints the tables and exits 1 if a check fails:
  - the float objects reference a double-precision maths function or a soft-float/double helper;
  - the worst-case stack of a public function cannot be bounded (recursion, unknown frame);
  - the 9D orthogonal update, sepahrs_update_dcm_orthogonal with everything it calls (library
    included), exceeds the budgets of 4 KiB of .text or 256 B of stack;
  - the full estimator on the default path (the default form and scheme; sepahrs_update: input checks, bias,
    low-pass, field monitor; and sepahrs_get_quaternion, what the minimal firmware calls per sample; the
    calibration left out, SEPAHRS_NO_MAG_CALIBRATION, its kernel's size printed beside) exceeds its guard against growth,
    PATH_GUARD_TEXT / PATH_GUARD_STACK (it is also printed against the 4 KiB / 256 B budgets, which it misses).

Beside the peers (PEERS): .text and worst-case stack of x-io Fusion's FusionAhrsUpdate and FusionAhrsGetQuaternion
in DIR/fusion/fusion_update.elf (the Makefile builds it with the same flags from bench/peers.py's sources, Fusion's
own code from DIR/fusion/FusionAhrs.o), and of Madgwick's and Mahony's updates in DIR/classic/{madgwick,mahony}
_update.elf (bench/classic_filters.h, their own code from DIR/classic/classic_filters.o), the same method; n/a
when one was not built, and never a failure.

Worst-case stack method:
  frames: the .su files (-fstack-usage) of our objects (OBJECTS); for library functions (newlib's libm,
  memcpy, ...), which come without .su, the prologue of their disassembly in the linked program
  (push/vpush/sub sp: registers x 4 bytes, d registers x 8, plus the immediate).
  call graph: `objdump -d` of the linked program: bl and b.w/b to another function (tail calls, counted
  as calls: an upper bound) and blx rN / bx rN (indirect). The runtime calls the kernels through the table of
  its form and scheme (state->kernels, from sepahrs_filter_kernels_of), narrowed per call site: where rN was
  loaded as the k-th pointer of state->kernels in the call's own block of straight-line code (the tracking
  forgets every register at a branch target; the offset of `kernels` in sepahrs_state from state_size.o), the
  call may reach the k-th function of every table sepahrs_filter_kernels_of refers to (relocations of the
  filter object: its code -> .rodata.TABLE -> functions, at offset 4 k); any other indirect call of a runtime
  function may reach the functions of the tables its own code refers to (the frame conversions of the
  getters), or every kernel if none. On the default path the kernels are narrowed further to the default
  form's and scheme's table, those an update calls (DEFAULT_KERNELS).
  The worst case of a function is its frame plus the largest worst case of its callees (max over paths).
  -fcallgraph-info=su writes the same graph per object (the .ci files); the objdump graph is used because
  it also covers the library and shows the calls left after inlining.
"""
import argparse
import json
import re
import subprocess
import sys
from pathlib import Path

from sepahrs.generated.python.model import FILTER_KERNELS, Params

REPO = Path(__file__).resolve().parents[1]
# The headers whose functions a firmware calls: the runtime's and the model's parameter functions.
PUBLIC_HEADERS = (REPO / "runtime" / "c" / "sepahrs.h", REPO / "generated" / "c" / "sepahrs_model.h")
PROTOTYPE = re.compile(r"^[a-z][\w ]*[\s*](sepahrs_\w+)\(", re.MULTILINE)  # a declaration at file scope
RUNTIME_OBJECT = "sepahrs.o"
FILTER_OBJECT = "sepahrs_filter_float.o"
PAPER_OBJECT = "sepahrs_paper_float.o"
OBJECTS = (RUNTIME_OBJECT, FILTER_OBJECT, PAPER_OBJECT)  # the library's, checked for double maths
MINIMAL_FILTER_OBJECT = "only/sepahrs_filter_default.o"
KERNEL_TABLES = "sepahrs_filter_kernels_of"  # the function that refers to the kernel tables
# Double-precision maths; the float forms end in f (sinf, sqrtf, ...).
DOUBLE_MATHS = {
    "sin", "cos", "tan", "asin", "acos", "atan", "atan2", "sinh", "cosh", "tanh", "asinh", "acosh", "atanh",
    "sqrt", "cbrt", "hypot", "exp", "exp2", "expm1", "log", "log2", "log10", "log1p", "pow", "fabs", "fmax",
    "fmin", "fmod", "floor", "ceil", "round", "trunc", "lround", "copysign", "erf", "erfc", "sincos", "fma",
    "remainder", "nearbyint", "rint", "ldexp", "frexp", "modf",
}
# ARM EABI double helpers (__aeabi_dadd, __aeabi_f2d, __aeabi_d2f, ...), libgcc's (__adddf3, ...), and the
# single-precision soft-float helpers (__aeabi_fadd, ...), which would mean the FPU is not used.
FORBIDDEN_HELPER = re.compile(r"^(__aeabi_d\w*|__aeabi_f2d|__aeabi_d2f|__aeabi_f\w*|__\w*[ds]f\d\w*|__\w*df\w*)$")
# The 9D orthogonal DCM update's budgets; the kernels an indirect call of the full estimator's update may reach
# on the default path: the default form's and scheme's table without reset, which sepahrs_init alone calls, and
# without the magnetometer calibration, which the minimal firmware leaves out (SEPAHRS_NO_MAG_CALIBRATION; its
# kernel's size is reported beside).
BUDGET_TEXT = 4096
BUDGET_STACK = 256
# The full estimator's default path: a guard against growth at today's size (CI fails above it): 30.7 KB and
# 592 B with the gyro bias's Kalman update in a kernel of its own (run every bias_update_period) beside the
# correction; the aim is BUDGET_TEXT + 4 KiB and BUDGET_STACK + 128 B.
PATH_GUARD_TEXT = 32 * 1024
PATH_GUARD_STACK = 640
DEFAULT_FILTER = (Params.attitude, Params.scheme)
DEFAULT_KERNELS = frozenset(name for role, name in FILTER_KERNELS[DEFAULT_FILTER].items()
                            if role not in ("reset", "calibrate"))
DEFAULT_PATH = "/".join(DEFAULT_FILTER)
PATH_ROOTS = ("sepahrs_update", "sepahrs_get_quaternion")  # what the minimal firmware calls per sample
PAPER_UPDATE = "sepahrs_update_dcm_orthogonal"


def public_functions():
    """The functions the public headers declare, in their order: the call graph's roots, and what the Makefile
    keeps in all_functions.elf (-u)."""
    return tuple(name for header in PUBLIC_HEADERS for name in PROTOTYPE.findall(header.read_text()))


def run(*command):
    return subprocess.run(command, capture_output=True, text=True, check=True).stdout


def forbidden_symbols(cross, objects):
    """{object: sorted forbidden undefined symbols}."""
    found = {}
    for obj in objects:
        names = {line.split()[-1] for line in run(f"{cross}nm", "-u", str(obj)).splitlines() if line.strip()}
        found[obj.name] = sorted(n for n in names if n in DOUBLE_MATHS or FORBIDDEN_HELPER.match(n))
    return found


def section_sizes(cross, objects):
    """{object: (text, data, bss)} from `size` (Berkeley format)."""
    sizes = {}
    for line in run(f"{cross}size", *map(str, objects)).splitlines()[1:]:
        text, data, bss, _, _, name = line.split()
        sizes[Path(name).name] = (int(text), int(data), int(bss))
    return sizes


def struct_sizes(cross, obj, prefix="sepahrs_sizeof_"):
    """{name: bytes} of state_size.c's char arrays named prefix + name: sized by sizeof (or by offsetof, for
    sepahrs_offsetof_)."""
    sizes = {}
    for line in run(f"{cross}nm", "-S", str(obj)).splitlines():
        parts = line.split()
        if len(parts) == 4 and parts[3].startswith(prefix):
            sizes[parts[3][len(prefix):]] = int(parts[1], 16)
    return sizes


def su_frames(build):
    """{function: bytes} from the .su files (the largest frame of a name that several files define, as a
    static helper may be); ValueError on a dynamic frame."""
    frames = {}
    for su in sorted(build.glob("*.su")):
        for line in su.read_text().splitlines():
            location, size, kind = line.rsplit("\t", 2)
            if kind != "static":
                raise ValueError(f"{su}: {location} has a {kind} frame")
            name = location.rsplit(":", 1)[-1]
            frames[name] = max(frames.get(name, 0), int(size))
    return frames


FUNCTION = re.compile(r"^[0-9a-f]+ <([^>]+)>:$")
INSTRUCTION = re.compile(r"^\s*([0-9a-f]+):\s+(\S+)\s*(.*)$")
BRANCH_TARGET = re.compile(r"^(?:b|cbn?z)\S*$")  # a branch, whose operands end in "ADDRESS <name+0x..>"
TARGET = re.compile(r"<([^>+]+)(\+0x[0-9a-f]+)?>")


def register_count(operands):
    """Registers in a {r4, r5, lr} / {d8-d11} / {s16-s19} list, and bytes per register."""
    count, width = 0, 4
    for part in operands.strip("{} ").split(","):
        part = part.strip()
        width = 8 if part.startswith("d") else 4
        if "-" in part:
            low, high = (int(re.sub(r"\D", "", x)) for x in part.split("-"))
            count += high - low + 1
        elif part:
            count += 1
    return count * width


# Instructions that write no core register (stores, compares, branches, pushes, FPU-only); any other writes its
# first operand, the first two (ldrd, the long multiplies), or the registers of its list (pop, ldm).
NO_REGISTER_WRITTEN = re.compile(r"^(str|cmp|cmn|tst|teq|cbn?z|it[te]*|nop|push|vst|vpush|vpop|vcmp|vmrs|vmsr|vldr"
                                 r"|vadd|vsub|vmul|vdiv|vsqrt|vabs|vneg|vfm|vnm|vml|vcvt|vsel|vmaxnm|vminnm|dmb|dsb|isb"
                                 r"|bx|b(eq|ne|cs|hs|cc|lo|mi|pl|vs|vc|hi|ls|ge|lt|gt|le|al)?)(\.[nw])?$")
TWO_WRITTEN = ("ldrd", "umull", "smull", "umlal", "smlal")
REGISTER = re.compile(r"^(r\d+|ip|lr|fp|sl|sb)$")
LOAD = re.compile(r"^ldr(\.w)?$")
OFFSET_LOAD = re.compile(r"^(\w+), \[(\w+)(?:, #(-?\d+))?\]")  # ldr rD, [rB] / [rB, #off]
CALL_CLOBBERED = ("r0", "r1", "r2", "r3", "ip", "lr")


def written_registers(mnemonic, operands):
    """The core registers an instruction writes (as far as the call-site tracking needs: a superset)."""
    if mnemonic.startswith("bl"):
        return CALL_CLOBBERED
    if NO_REGISTER_WRITTEN.match(mnemonic):
        return ()
    if mnemonic.startswith(("pop", "ldm")):
        return tuple(r.strip() for r in operands[operands.index("{") + 1:operands.index("}")].split(","))
    fields = [field.strip().rstrip("!") for field in operands.split(",")]
    written = fields[:2] if mnemonic.split(".")[0] in TWO_WRITTEN else fields[:1]
    return tuple(field for field in written if REGISTER.match(field))


def kernel_slot_tracked(registers, mnemonic, operands, kernels_offset):
    """Updates {register: "kernels" (it holds state->kernels) or ("slot", k) (it holds that table's k-th function
    pointer)} for one instruction, in program order; a register written otherwise is forgotten."""
    load = OFFSET_LOAD.match(operands) if LOAD.match(mnemonic) else None
    if load:
        target, base, offset = load.group(1), load.group(2), int(load.group(3) or 0)
        if offset == kernels_offset and registers.get(base) != "kernels":
            registers[target] = "kernels"
        elif registers.get(base) == "kernels" and offset % 4 == 0:
            registers[target] = ("slot", offset // 4)
        else:
            registers.pop(target, None)
        return
    move = re.match(r"^(\w+), (\w+)$", operands) if mnemonic in ("mov", "mov.w") else None
    if move and move.group(2) in registers:
        registers[move.group(1)] = registers[move.group(2)]
        return
    for register in written_registers(mnemonic, operands):
        registers.pop(register, None)


def disassembly(cross, elf, kernels_offset=None):
    """{function: {"frame": prologue bytes, "calls": set, "indirect": bool, "sites": list}} of the linked
    program; "sites" holds, for each indirect call (blx rN, bx rN), the kernel slot it calls (rN loaded from
    state->kernels at kernels_offset: the k-th function pointer of sepahrs_filter_kernels) or None (anything
    else). The tracking follows the code in address order and forgets every register at a branch target (a
    join of paths), so a slot is taken only where the load and the call are in one block of straight-line code
    (with the kernels pointer loaded there too); None stays the conservative answer."""
    lines = run(f"{cross}objdump", "-d", "--no-show-raw-insn", str(elf)).splitlines()
    joins = set()
    for line in lines:
        instruction = INSTRUCTION.match(line)
        if instruction and BRANCH_TARGET.match(instruction.group(2)) and "<" in instruction.group(3):
            joins.add(instruction.group(3).split()[-2])
    functions, current = {}, None
    for line in lines:
        header = FUNCTION.match(line)
        if header:
            current = functions.setdefault(header.group(1), {"frame": 0, "calls": set(), "indirect": False,
                                                             "sites": []})
            name, registers = header.group(1), {}
            continue
        instruction = INSTRUCTION.match(line)
        if current is None or instruction is None:
            continue
        address, mnemonic, operands = instruction.groups()
        if address in joins:
            registers.clear()
        if mnemonic in ("push", "push.w", "stmdb") and "sp" not in operands.split("{")[0].replace("sp!", "sp"):
            current["frame"] += register_count(operands[operands.index("{"):])
        elif mnemonic in ("push", "push.w"):
            current["frame"] += register_count(operands)
        elif mnemonic == "vpush":
            current["frame"] += register_count(operands)
        elif mnemonic in ("sub", "sub.w", "subw") and operands.startswith("sp,"):
            current["frame"] += int(operands.split("#")[-1].split()[0], 0)
        elif mnemonic in ("bl", "blx") and "<" in operands:
            current["calls"].add(TARGET.search(operands).group(1))
        elif mnemonic == "blx" or (mnemonic == "bx" and operands != "lr"):
            current["indirect"] = True
            slot = registers.get(operands.strip()) if kernels_offset is not None else None
            current["sites"].append(slot[1] if isinstance(slot, tuple) else None)
        elif mnemonic.startswith("b") and "<" in operands:
            target = TARGET.search(operands)
            if target.group(1) != name and target.group(2) is None:
                current["calls"].add(target.group(1))  # a tail call
        kernel_slot_tracked(registers, mnemonic, operands, kernels_offset)
    return functions


def table_entries(cross, obj):
    """{function: the functions stored in the tables (.rodata/.data sections) that its code refers to}, for
    each function of the object."""
    tables, uses, section = {}, {}, None
    for line in run(f"{cross}readelf", "-rW", str(obj)).splitlines():
        if line.startswith("Relocation section"):
            section = line.split("'")[1]
        elif section and "R_ARM_" in line:
            symbol = line.split()[-1]
            if section.startswith(".rel.text."):
                uses.setdefault(section[len(".rel.text."):], set()).add(symbol)
            elif "R_ARM_ABS32" in line:
                tables.setdefault(section[len(".rel"):], set()).add(symbol)
    return {function: set().union(*(tables.get(symbol, set()) for symbol in symbols))
            for function, symbols in uses.items()}


def kernel_table_entries(cross, obj):
    """The functions the kernel tables of a filter object hold."""
    return table_entries(cross, obj).get(KERNEL_TABLES, set())


def kernel_slots(cross, obj):
    """{k: the functions at the k-th pointer of the kernel tables (sepahrs_filter_kernels: reset, start, predict,
    align_heading, correct, calibrate)} of a filter object: its relocations' offsets in each table / 4."""
    referred, section, slots = set(), None, {}
    relocations = []
    for line in run(f"{cross}readelf", "-rW", str(obj)).splitlines():
        if line.startswith("Relocation section"):
            section = line.split("'")[1]
        elif section and "R_ARM_" in line:
            if section == f".rel.text.{KERNEL_TABLES}":
                referred.add(line.split()[-1])
            elif "R_ARM_ABS32" in line:
                relocations.append((section[len(".rel"):], int(line.split()[0], 16), line.split()[-1]))
    for table, offset, symbol in relocations:
        if table in referred:
            slots.setdefault(offset // 4, set()).add(symbol)
    return slots


def indirect_targets(graph, runtime_functions, slots, runtime_tables):
    """{function: the functions its indirect calls may reach} for each runtime function that calls through a
    pointer: at a call site of a known kernel slot, that slot's kernels; at any other, the functions of the tables
    its own code refers to (runtime_tables: the frame conversions), or every kernel if it refers to none."""
    every_kernel = set().union(*slots.values())
    targets = {}
    for function in runtime_functions:
        node = graph.get(function, {})
        if node.get("indirect"):
            targets[function] = set().union(*(slots.get(site, every_kernel) if site is not None
                                              else runtime_tables.get(function) or every_kernel
                                              for site in node["sites"]))
    return targets


def callees(function, graph, targets):
    """Direct callees, and the indirect ones from `targets` ({function: set}) if it calls through a pointer."""
    node = graph.get(function, {"calls": set(), "indirect": False})
    indirect = targets.get(function, set()) if node["indirect"] else set()
    if node["indirect"] and not indirect:
        raise ValueError(f"{function} makes an indirect call to an unknown target")
    return set(node["calls"]) | indirect


def worst_stack(function, graph, frames, targets, stack=()):
    """(bytes, path) of the deepest call path from `function`; ValueError on recursion or a missing frame."""
    if function in stack:
        raise ValueError(f"recursion: {' -> '.join(stack + (function,))}")
    if function not in frames:
        raise ValueError(f"no frame size for {function}")
    best = (0, ())
    for callee in sorted(callees(function, graph, targets)):
        best = max(best, worst_stack(callee, graph, frames, targets, stack + (function,)))
    return frames[function] + best[0], (function,) + best[1]


def reachable(function, graph, targets, seen=None):
    """Every function a call from `function` may reach (itself included)."""
    seen = set() if seen is None else seen
    if function not in seen:
        seen.add(function)
        for callee in callees(function, graph, targets):
            reachable(callee, graph, targets, seen)
    return seen


def symbol_sizes(cross, elf):
    """{function: bytes} of the linked program (nm -S)."""
    sizes = {}
    for line in run(f"{cross}nm", "-S", "--size-sort", str(elf)).splitlines():
        parts = line.split()
        if len(parts) == 4 and parts[2] in "tTwW":
            sizes[parts[3]] = int(parts[1], 16)
    return sizes


def origin(function, runtime_functions, kernel_functions):
    if function in kernel_functions:
        return "kernels"
    if function in runtime_functions:
        return "runtime"
    return "library"


def defined_functions(cross, obj):
    return {line.split()[-1] for line in run(f"{cross}nm", str(obj)).splitlines()
            if len(line.split()) == 3 and line.split()[1] in "tT"}


def paper_update(build, cross, su):
    """.text (every function it may reach, library included) and worst-case stack of PAPER_UPDATE in
    paper_orthogonal.elf."""
    elf = build / "paper_orthogonal.elf"
    graph = disassembly(cross, elf)
    frames = {name: node["frame"] for name, node in graph.items()}
    frames.update(su)
    sizes = symbol_sizes(cross, elf)
    functions = reachable(PAPER_UPDATE, graph, {})
    depth, path = worst_stack(PAPER_UPDATE, graph, frames, {})
    return {"text": sum(sizes.get(f, 0) for f in functions), "stack": depth, "stack_path": path,
            "functions": sorted(((sizes.get(f, 0), f) for f in functions), reverse=True)}


def budget_problems(result):
    """The budgets of the 9D orthogonal update and the full estimator's path guards that are exceeded, as
    messages."""
    paper = result["paper_update"]
    problems = []
    if paper["text"] > BUDGET_TEXT:
        problems.append(f"{PAPER_UPDATE}: .text {paper['text']} B > {BUDGET_TEXT} B")
    if paper["stack"] > BUDGET_STACK:
        problems.append(f"{PAPER_UPDATE}: stack {paper['stack']} B > {BUDGET_STACK} B")
    path = result["default_path"]
    if path["text_runtime_and_kernels"] > PATH_GUARD_TEXT:
        problems.append(f"{DEFAULT_PATH} path: .text {path['text_runtime_and_kernels']} B > {PATH_GUARD_TEXT} B")
    if path["stack"] > PATH_GUARD_STACK:
        problems.append(f"{DEFAULT_PATH} path: stack {path['stack']} B > {PATH_GUARD_STACK} B")
    return problems


def default_path(graph, frames, sizes, targets, runtime_functions, kernel_functions, kernels):
    """Stack of sepahrs_update and .text of what PATH_ROOTS may reach, the indirect calls' kernels (of `kernels`,
    the tables') narrowed to DEFAULT_KERNELS."""
    narrowed = {f: {t for t in ts if t not in kernels or t in DEFAULT_KERNELS} for f, ts in targets.items()}
    depth, path = worst_stack("sepahrs_update", graph, frames, narrowed)
    path_functions = set().union(*(reachable(root, graph, narrowed) for root in PATH_ROOTS))
    by_origin = {}
    for function in path_functions:
        key = origin(function, runtime_functions, kernel_functions)
        by_origin[key] = by_origin.get(key, 0) + sizes.get(function, 0)
    return {
        "stack": depth, "stack_path": path, "targets": sorted(set().union(*narrowed.values()) & kernels),
        "stack_frames": [frames[f] for f in path],
        "stack_without_library": sum(frames[f] for f in path if origin(f, runtime_functions, kernel_functions)
                                     != "library"),
        "text_by_origin": by_origin,
        "text_runtime_and_kernels": by_origin.get("runtime", 0) + by_origin.get("kernels", 0),
        "functions": sorted(((sizes.get(f, 0), f) for f in path_functions), reverse=True),
    }


# The peers' 9D updates beside sepahrs' path, each a program of its own folder built with the same flags
# (Makefile): x-io Fusion's (fusion_update.c and FusionAhrs.c from bench/peers.py; not built without the sources,
# then the report reads n/a), Madgwick's and Mahony's (classic_update.c and classic_filters.c).
# {name: (folder, program, the object of its own code, what the program calls per sample)}
PEERS = {
    "x-io Fusion 1.3.3": ("fusion", "fusion_update.elf", "FusionAhrs.o",
                          ("FusionAhrsUpdate", "FusionAhrsGetQuaternion")),
    "Madgwick": ("classic", "madgwick_update.elf", "classic_filters.o", ("madgwick_update",)),
    "Mahony": ("classic", "mahony_update.elf", "classic_filters.o", ("mahony_update",)),
}


def peer_update(build, cross, folder, program, own_object, roots):
    """.text of what `roots` may reach in the peer's program, its own (own_object's) and the library's, and the
    worst-case stack of roots[0] (None, with the reason, if it cannot be bounded); None if it was not built."""
    elf = build / folder / program
    if not elf.is_file():
        return None
    graph = disassembly(cross, elf)
    frames = {name: node["frame"] for name, node in graph.items()}
    frames.update(su_frames(build / folder))
    sizes = symbol_sizes(cross, elf)
    own = defined_functions(cross, build / folder / own_object)
    functions = set().union(*(reachable(root, graph, {}) for root in roots))
    try:
        depth, path = worst_stack(roots[0], graph, frames, {})
    except ValueError as error:
        depth, path = None, (str(error),)
    return {"roots": roots, "text": sum(sizes.get(f, 0) for f in functions & own),
            "text_library": sum(sizes.get(f, 0) for f in functions - own), "stack": depth, "stack_path": path,
            "functions": sorted(((sizes.get(f, 0), f) for f in functions), reverse=True)}


def print_peer_updates(result):
    """sepahrs' per-sample path and the peers', side by side."""
    ortho = result["default_path"]
    print("\n== beside the peers (fusion_update.c: x-io's settings; classic_update.c; the same flags, --gc-sections; "
          "bytes)")
    print("| per-sample path | .text (own code) | .text (library) | worst-case stack |\n|---|---:|---:|---:|")
    print(f"| sepahrs: {' + '.join(PATH_ROOTS)}, {DEFAULT_PATH} | {ortho['text_runtime_and_kernels']} "
          f"| {ortho['text_by_origin'].get('library', 0)} | {ortho['stack']} |")
    for name, (_, _, _, roots) in PEERS.items():
        peer = result["peer_updates"][name]
        if peer is None:
            print(f"| {name}: {' + '.join(roots)} | n/a | n/a | n/a |")
            continue
        print(f"| {name}: {' + '.join(roots)} | {peer['text']} | {peer['text_library']} "
              f"| {'n/a' if peer['stack'] is None else peer['stack']} |")
    for name, peer in result["peer_updates"].items():
        if peer is None:
            print(f"({name} not built: for x-io Fusion, no sources from bench/peers.py)")
        else:
            print(f"{name}'s functions: " + ", ".join(f"{f} {s}" for s, f in peer["functions"])
                  + f"; deepest: {' -> '.join(peer['stack_path'])}")


def report(build, cross):
    objects = [build / name for name in OBJECTS]
    result = {"forbidden": forbidden_symbols(cross, objects), "sections": section_sizes(cross, objects),
              "structs": struct_sizes(cross, build / "state_size.o")}
    elf = build / "minimal_orthogonal.elf"
    graph = disassembly(cross, build / "all_functions.elf", struct_sizes(cross, build / "state_size.o",
                                                                         "sepahrs_offsetof_")["state_kernels"])
    su = su_frames(build)
    frames = {name: node["frame"] for name, node in graph.items()}
    frames.update(su)
    runtime_functions = defined_functions(cross, build / RUNTIME_OBJECT)
    kernel_functions = defined_functions(cross, build / FILTER_OBJECT) | defined_functions(cross, build / PAPER_OBJECT)
    kernels = kernel_table_entries(cross, build / FILTER_OBJECT)
    targets = indirect_targets(graph, runtime_functions, kernel_slots(cross, build / FILTER_OBJECT),
                               table_entries(cross, build / RUNTIME_OBJECT))
    result["indirect_targets"] = sorted(kernels)
    result["call_targets"] = {function: sorted(found) for function, found in targets.items()}
    result["minimal_firmware_targets"] = sorted(kernel_table_entries(cross, build / MINIMAL_FILTER_OBJECT))
    sizes = symbol_sizes(cross, elf)
    result["stack"] = {}
    for function in public_functions():
        if function in graph:
            depth, path = worst_stack(function, graph, frames, targets)
            result["stack"][function] = {"bytes": depth, "path": path, "frame": frames[function]}
    result["default_path"] = default_path(graph, frames, sizes, targets, runtime_functions, kernel_functions, kernels)
    result["paper_update"] = paper_update(build, cross, su)
    result["kernel_sizes"] = sorted(((sizes[f], f) for f in kernel_functions if f in sizes), reverse=True)
    calibrate = FILTER_KERNELS[DEFAULT_FILTER]["calibrate"]
    every_size = symbol_sizes(cross, build / "all_functions.elf")  # the kernel with the code it calls (its body)
    result["calibration_kernel"] = sum(every_size.get(f, 0) for f in reachable(calibrate, graph, {})
                                       if origin(f, runtime_functions, kernel_functions) == "kernels")
    result["linked_text"] = int(run(f"{cross}size", str(elf)).splitlines()[1].split()[0])
    result["peer_updates"] = {name: peer_update(build, cross, *peer) for name, peer in PEERS.items()}
    return result


def print_report(result):
    print("== sections per object (arm-none-eabi-size, bytes)")
    print(f"{'object':28} {'.text':>7} {'.data':>6} {'.bss':>6}")
    for name, (text, data, bss) in result["sections"].items():
        print(f"{name:28} {text:7} {data:6} {bss:6}")
    print("\n== struct sizes (float, Cortex-M4): " + ", ".join(f"sizeof(sepahrs_{k}) = {v} B"
                                                          for k, v in result["structs"].items()))
    print("\n== worst-case stack of the public functions (bytes; at each indirect call, every kernel of the slot it "
          "loads, in every table)")
    for function, entry in result["stack"].items():
        print(f"{function:26} {entry['bytes']:5}  (own frame {entry['frame']}; deepest: {' -> '.join(entry['path'])})")
    paper = result["paper_update"]
    print(f"\n== the 9D orthogonal update: {PAPER_UPDATE} (the paper's filter as one generated function) with "
          "everything it calls")
    print(f".text {paper['text']} B (budget {BUDGET_TEXT}: {'met' if paper['text'] <= BUDGET_TEXT else 'NOT met'}): "
          + ", ".join(f"{f} {s}" for s, f in paper["functions"]))
    print(f"stack {paper['stack']} B (budget {BUDGET_STACK}: {'met' if paper['stack'] <= BUDGET_STACK else 'NOT met'}):"
          f" {' -> '.join(paper['stack_path'])}")
    ortho = result["default_path"]
    print(f"\n== the full estimator, {DEFAULT_PATH}: {' and '.join(PATH_ROOTS)} with the indirect calls narrowed to "
          + ", ".join(ortho["targets"]))
    text = ortho["text_runtime_and_kernels"]
    print(f".text runtime + kernels on the path: {text} B (guard {PATH_GUARD_TEXT}: "
          f"{'met' if text <= PATH_GUARD_TEXT else 'NOT met'}; within {BUDGET_TEXT}: "
          f"{'yes' if text <= BUDGET_TEXT else 'no'}); by origin: {ortho['text_by_origin']}")
    within = "yes" if ortho["stack"] <= BUDGET_STACK else "no"
    guard = "met" if ortho["stack"] <= PATH_GUARD_STACK else "NOT met"
    print(f"stack of sepahrs_update: {ortho['stack']} B (guard {PATH_GUARD_STACK}: {guard}; within {BUDGET_STACK}: "
          f"{within});"
          f" deepest: {' -> '.join(f'{f} [{b}]' for f, b in zip(ortho['stack_path'], ortho['stack_frames']))};"
          f" runtime + kernel frames on it: {ortho['stack_without_library']} B")
    print("largest functions on the path: " + ", ".join(f"{f} {s}" for s, f in ortho["functions"][:8]))
    calibrate = FILTER_KERNELS[DEFAULT_FILTER]["calibrate"]
    print(f"with mag_calibration (built without SEPAHRS_NO_MAG_CALIBRATION): + {calibrate} and the kernel code it "
          f"calls, {result['calibration_kernel']} B")
    print(f"\n== linked minimal firmware (the default estimator, kernels built with SEPAHRS_ONLY_*, --gc-sections):"
          f" .text {result['linked_text']} B; its kernel tables hold {', '.join(result['minimal_firmware_targets'])}")
    print("kernel sizes (nm --size-sort, bytes): " + ", ".join(f"{f} {s}" for s, f in result["kernel_sizes"][:12]))
    print("\n== double-precision / soft-float symbols referenced by the float objects")
    for name, symbols in result["forbidden"].items():
        print(f"{name:28} {', '.join(symbols) if symbols else 'none'}")
    print_peer_updates(result)


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--build", type=Path, help="build folder of embedded/Makefile")
    parser.add_argument("--public", action="store_true", help="print the public functions (the Makefile's -u list) "
                                                                "and exit")
    parser.add_argument("--cross", default="arm-none-eabi-", help="tool prefix (default arm-none-eabi-)")
    parser.add_argument("--json", type=Path, help="also write the report as JSON here")
    args = parser.parse_args()
    if args.public:
        print(" ".join(public_functions()))
        return 0
    if args.build is None:
        parser.error("--build is required")
    try:
        result = report(args.build, args.cross)
    except ValueError as error:
        print(f"stack analysis failed: {error}", file=sys.stderr)
        return 1
    print_report(result)
    if args.json:
        args.json.write_text(json.dumps(result, indent=1, default=list))
    failed = False
    if any(result["forbidden"].values()):
        print("FAIL: the float build references double-precision maths or soft-float helpers", file=sys.stderr)
        failed = True
    for problem in budget_problems(result):
        print(f"FAIL: budget exceeded: {problem}", file=sys.stderr)
        failed = True
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
