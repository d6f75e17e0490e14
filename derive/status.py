"""The status flags of a sample, once: bit, name, meaning, and for the rejections the reason
that strict mode reports. The kernels compute the flags they decide (`bits`); the runtimes
add the ones about the call (a rejected sample, no attitude yet, invalid parameters).
`sepahrs generate` writes the C enum, the Python IntFlag and the docs' legend from here."""
from dataclasses import dataclass


@dataclass(frozen=True)
class Flag:
    name: str
    value: int
    doc: str
    rejection: str = ""   # strict mode raises with this reason when the flag is set


FLAGS = (
    Flag("OK", 0, "the sample was used in full"),
    Flag("ACC_REJECTED", 1, "accelerometer invalid (not finite, beyond acc_max, zero or overflowing), the "
         "interval's mean gated by acc_rejection: no accelerometer stage; or, before the start, not within 20 % of "
         "g: no attitude started on it",
         "accelerometer rejected: not finite, beyond acc_max, zero or overflowing, or | |a| / g - 1 | > "
         "acc_rejection"),
    Flag("MAG_REJECTED", 2, "magnetometer zero, overflowing or within asin(mag_min_horizontal) of the up vector: no "
         "magnetometer stage; or, with mag_calibration, the calibration's step on it not finite (a reading or hard "
         "iron near the largest real): the calibration kept",
         "magnetometer rejected: zero, overflowing or within asin(mag_min_horizontal) of the up vector (no heading "
         "information), or the online calibration's step on it not finite"),
    Flag("MAG_MISSING", 4, "magnetometer absent or not finite: no magnetometer stage"),
    Flag("GYR_SATURATED", 8, "gyroscope clipped to +-gyr_saturation, or its step angle to 1 rad"),
    Flag("SAMPLE_REJECTED", 16, "gyroscope or dt invalid, or a kernel result that is not a valid state: the state "
         "is unchanged (a correction's: its prediction kept)",
         "sample rejected: gyroscope not finite, dt <= 0, not finite or > dt_max, or the kernel result was not a "
         "valid state"),
    Flag("NOT_INITIALISED", 32, "no attitude yet (no accepted accelerometer so far)"),
    Flag("ERROR_PARAMS", 64, "invalid parameters (sepahrs_init failed); every later update returns it"),
    Flag("MAG_DISTURBED", 128, "the field monitor sees a disturbance: heading correction stopped or weighted"),
    Flag("AT_REST", 256, "the rest detector sees the sensor still: the bias follows the rate"),
    Flag("ERROR_BUILD", 1024, "this build's NaN and inf checks do not work (compiled with options that assume NaN "
         "and inf away without saying so): sepahrs_init refuses to run; every later update returns it"),
    Flag("RESTARTED", 512, "after a gap (gap_time of rejected or saturated samples) the attitude was restarted from "
         "this sample's accelerometer and magnetometer, keeping the bias, the field and the heading bias"),
)
VALUES = {flag.name: flag.value for flag in FLAGS}


def bits(**flags):
    """The status value of flags given as 0/1 expressions by name: sum of flag * bit."""
    unknown = sorted(set(flags) - set(VALUES))
    assert not unknown, f"unknown status flags {unknown}"
    return sum(value * VALUES[name] for name, value in flags.items())
