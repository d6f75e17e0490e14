"""Status flags of one sample: the same values as the C runtime's SEPAHRS_* (runtime/c/sepahrs.h)."""
import enum


class Status(enum.IntFlag):
    """Bit flags returned per sample; several may be set at once."""
    OK = 0                  # the sample was used in full
    ACC_REJECTED = 1        # accelerometer invalid, or gated by acc_rejection: no accelerometer stage
    MAG_REJECTED = 2        # magnetometer zero or parallel to the up vector: no magnetometer stage
    MAG_MISSING = 4         # magnetometer None or not finite: no magnetometer stage
    GYR_SATURATED = 8       # gyroscope clipped to +-gyr_saturation
    SAMPLE_REJECTED = 16    # gyroscope or dt invalid, or kernel result invalid: state unchanged
    NOT_INITIALISED = 32    # no attitude yet (no accepted accelerometer so far)
    ERROR_PARAMS = 64       # C sepahrs_init only: invalid parameters (Python raises ValueError instead)
    MAG_DISTURBED = 128     # the field monitor sees a disturbance: heading correction stopped or weighted
    AT_REST = 256           # the rest detector sees the sensor still: the bias follows the rate


# The flags that reject (part of) a sample, with the reason `strict` mode reports.
REJECTIONS = {
    Status.SAMPLE_REJECTED: "sample rejected: gyroscope not finite, dt <= 0, not finite or > dt_max, "
                            "or the kernel result was not a valid state",
    Status.ACC_REJECTED: "accelerometer rejected: not finite, beyond acc_max, zero or overflowing, "
                         "or | |a| / g - 1 | > acc_rejection",
    Status.MAG_REJECTED: "magnetometer rejected: zero or within asin(mag_min_horizontal) of the up vector "
                         "(no heading information)",
}


def rejection_reasons(status):
    """The reasons of every rejection flag in `status`, '; '-joined ('' if none)."""
    return "; ".join(reason for flag, reason in REJECTIONS.items() if status & flag)
