/*
 * x-io Fusion's 9D update embedded as the minimal firmware embeds sepahrs (minimal_orthogonal.c): FusionAhrsUpdate
 * with x-io's recommended settings (ENU, gain 0.5, gyroscope range 2000 deg/s, rejections 10 deg, timeout 5 s)
 * and FusionAhrsGetQuaternion per sample, fed from volatile "sensor registers" (deg/s, g, any unit). Linked with
 * --gc-sections for the report's comparison (report.py); Fusion's sources come from bench/peers.py (Makefile).
 */
#include "fusion_settings.h"

volatile float sensor_gyr[3], sensor_acc[3], sensor_mag[3], output_quaternion[4];

int main(void)
{
    static FusionAhrs ahrs;
    const FusionAhrsSettings settings = fusion_recommended_settings(100.0f);
    FusionVector gyr, acc, mag;
    FusionQuaternion q;
    int i, k;
    FusionAhrsInitialise(&ahrs);
    FusionAhrsSetSettings(&ahrs, &settings);
    for (k = 0; k < 1000; ++k) {
        for (i = 0; i < 3; ++i) {
            gyr.array[i] = sensor_gyr[i];
            acc.array[i] = sensor_acc[i];
            mag.array[i] = sensor_mag[i];
        }
        FusionAhrsUpdate(&ahrs, gyr, acc, mag);
        q = FusionAhrsGetQuaternion(&ahrs);
        for (i = 0; i < 4; ++i) {
            output_quaternion[i] = q.array[i];
        }
    }
    return 0;
}
