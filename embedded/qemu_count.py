"""Instructions per sepahrs_update executed on the Cortex-M4F (QEMU), and a cycle estimate.

Usage: python3 -m embedded.qemu_count [--build DIR] [--first 100] [--samples 200]   (from the repository root)
Builds replay.c twice for the default estimator (orthogonal scheme, heading-offset form) with -DREPLAY_QUIET (no
getter, no output): once for the first FIRST samples and once for FIRST + SAMPLES. QEMU runs each one instruction
per translation block (-singlestep) and logs every block executed (-d exec,nochain), so the log has one
line per executed instruction; the difference of the two counts over SAMPLES is the mean per update of
the samples FIRST .. FIRST + SAMPLES of the simulated recording (9D updates, filter running).

The cycle estimate weights the executed instructions by the Cortex-M4 timings of the ARM Technical
Reference Manual (zero-wait-state memory): 1 cycle for ALU and single-precision add/multiply, 2 for a
load, 3 for a fused/chained multiply-add, 14 for VDIV/VSQRT, 1 + N for push/pop/vpush/vpop of N
registers, 2 for a taken branch or call (+pipeline refill, taken as 1 extra); real parts add flash wait
states (e.g. ~0-20 % at 168 MHz with the ART accelerator). It is an estimate, not a measurement.
"""
import argparse
import collections
import re
import subprocess
import sys
import tempfile
from pathlib import Path

from sepahrs.generated.python.model import FILTER_KERNELS, Params

from . import replay_samples

HERE = Path(__file__).resolve().parent
# replay.c's index of the default estimator (the model's order of filters, SEPAHRS_FILTER_KINDS).
DEFAULT_FILTER = list(FILTER_KERNELS).index((Params.attitude, Params.scheme))
QEMU = ["qemu-system-arm", "-M", "mps2-an386", "-cpu", "cortex-m4", "-nographic", "-monitor", "none",
        "-serial", "none"]
TRACE_PC = re.compile(r"^Trace \d+: \S+ \[[0-9a-f]+/([0-9a-f]+)/")
INSTRUCTION = re.compile(r"^\s*([0-9a-f]+):\s+(\S+)\s*(.*)$")


def qemu_command(elf, semihosting_file, log):
    return QEMU + ["-chardev", f"file,id=sh,path={semihosting_file}",
                   "-semihosting-config", "enable=on,target=native,chardev=sh",
                   "-singlestep", "-d", "exec,nochain", "-D", str(log), "-kernel", str(elf)]


def built(build, samples, name, limit):
    defines = f"-DREPLAY_ONLY={DEFAULT_FILTER} -DREPLAY_LIMIT={limit} -DREPLAY_QUIET"
    subprocess.run(["make", "-s", "-C", str(HERE), f"BUILD={build}", f"SAMPLES={samples}", f"REPLAY_NAME={name}",
                    f"REPLAY_DEFINES={defines}", f"{build}/{name}.elf"], check=True)
    return build / f"{name}.elf"


def executed_pcs(elf, build):
    """Counter of the PCs executed by the program (one log line per instruction)."""
    log = build / (elf.stem + ".log")
    subprocess.run(qemu_command(elf, build / (elf.stem + ".out"), log), check=True, timeout=600)
    pcs = collections.Counter()
    with open(log) as lines:
        for line in lines:
            match = TRACE_PC.match(line)
            if match:
                pcs[int(match.group(1), 16)] += 1
    return pcs


def mnemonics(elf, cross="arm-none-eabi-"):
    """{address: (mnemonic, operands)} of the program."""
    listing = subprocess.run([f"{cross}objdump", "-d", "--no-show-raw-insn", str(elf)],
                             capture_output=True, text=True, check=True).stdout
    table = {}
    for line in listing.splitlines():
        match = INSTRUCTION.match(line)
        if match:
            table[int(match.group(1), 16)] = (match.group(2), match.group(3))
    return table


def register_count(operands):
    count = 0
    for part in operands.strip("{} ").split(","):
        part = part.strip()
        if "-" in part:
            low, high = (int(re.sub(r"\D", "", x)) for x in part.split("-"))
            count += high - low + 1
        elif part:
            count += 1
    return count


def cycles(mnemonic, operands):
    """Estimated Cortex-M4F cycles of one executed instruction (see the module docstring)."""
    base = mnemonic.split(".")[0]
    if base in ("vdiv", "vsqrt"):
        return 14
    if base in ("vfma", "vfms", "vfnma", "vfnms", "vmla", "vmls", "vnmla", "vnmls"):
        return 3
    if base in ("push", "pop", "vpush", "vpop", "ldmia", "stmia", "ldm", "stm", "stmdb"):
        return 1 + register_count(operands[operands.find("{"):])
    if base.startswith(("ldr", "vldr")):
        return 2
    if base in ("bl", "blx", "bx") or (base.startswith("b") and base not in ("bic", "bics", "bfi", "bfc")):
        return 2
    return 1


def per_update(build, samples_folder, first, count):
    short = executed_pcs(built(build, samples_folder, "count_short", first), build)
    long_elf = built(build, samples_folder, "count_long", first + count)
    long = executed_pcs(long_elf, build)
    table = mnemonics(long_elf)
    short_table = mnemonics(build / "count_short.elf")
    instructions = (sum(long.values()) - sum(short.values())) / count
    estimate = (sum(n * cycles(*table[pc]) for pc, n in long.items() if pc in table)
                - sum(n * cycles(*short_table[pc]) for pc, n in short.items() if pc in short_table)) / count
    fpu = (sum(n for pc, n in long.items() if pc in table and table[pc][0].startswith("v"))
           - sum(n for pc, n in short.items() if pc in short_table and short_table[pc][0].startswith("v"))) / count
    return instructions, estimate, fpu


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--build", type=Path, help="build folder (default: a temporary one)")
    parser.add_argument("--first", type=int, default=100, help="samples before the counted ones (default 100)")
    parser.add_argument("--samples", type=int, default=200, help="samples counted (default 200)")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        build = args.build or Path(tmp)
        build.mkdir(parents=True, exist_ok=True)
        replay_samples.write(build)
        instructions, estimate, fpu = per_update(build, build, args.first, args.samples)
    print(f"sepahrs_update, the default estimator ({Params.attitude}/{Params.scheme}), float, Cortex-M4F (QEMU "
          f"mps2-an386), samples {args.first}..{args.first + args.samples} of the simulated recording:")
    print(f"  instructions executed per update: {instructions:.0f} (FPU instructions: {fpu:.0f})")
    print(f"  estimated cycles per update (TRM timings, zero wait states): {estimate:.0f}"
          f" -> {estimate / 168:.1f} us at 168 MHz, {estimate / 80:.1f} us at 80 MHz")
    return 0


if __name__ == "__main__":
    sys.exit(main())
