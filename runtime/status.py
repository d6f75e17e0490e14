"""Status flags of one sample: the same values as the C runtime's SEPAHRS_* (runtime/c/sepahrs.h)."""
import enum


class Status(enum.IntFlag):
    """Bit flags returned per sample; several may be set at once."""
    OK = 0                  # the sample was used in full
    ACC_REJECTED = 1        # accelerometer not used: gyroscope-only prediction
    MAG_REJECTED = 2        # magnetometer zero or parallel to the accelerometer: 6D update
    MAG_MISSING = 4         # magnetometer None or not finite: 6D update
    GYR_SATURATED = 8       # gyroscope clipped to +-gyr_saturation
    SAMPLE_REJECTED = 16    # gyroscope or dt invalid, or kernel result invalid: state unchanged
    NOT_INITIALISED = 32    # no attitude yet (no accepted accelerometer so far)
    ERROR_PARAMS = 64       # C sepahrs_init only: invalid parameters (Python raises ValueError instead)


# The flags that reject (part of) a sample, with the reason `strict` mode reports.
REJECTIONS = {
    Status.SAMPLE_REJECTED: "sample rejected: gyroscope not finite, dt <= 0, not finite or > dt_max, "
                            "or the kernel result was not a valid attitude",
    Status.ACC_REJECTED: "accelerometer rejected: not finite, zero, or | |a| / g - 1 | > acc_rejection",
    Status.MAG_REJECTED: "magnetometer rejected: zero or within asin(mag_min_horizontal) of the accelerometer "
                         "(no heading information)",
}


def rejection_reasons(status):
    """The reasons of every rejection flag in `status`, '; '-joined ('' if none)."""
    return "; ".join(reason for flag, reason in REJECTIONS.items() if status & flag)
