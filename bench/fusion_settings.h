/*
 * x-io Fusion's recommended AHRS settings (Fusion's README), ENU as sepahrs: gain 0.5, gyroscope range 2000
 * deg/s, acceleration and magnetic rejection 10 deg, rejection timeout 5 s. Shared by the x86 count
 * (bench/fusion_driver.c) and the M4F size build (embedded/fusion_update.c).
 */
#ifndef FUSION_SETTINGS_H
#define FUSION_SETTINGS_H

#include "FusionAhrs.h"

static inline FusionAhrsSettings fusion_recommended_settings(float sample_rate)
{
    const FusionAhrsSettings settings = {
        .sampleRate = sample_rate,
        .convention = FusionConventionEnu,
        .gain = 0.5f,
        .gyroscopeRange = 2000.0f,
        .accelerationRejection = 10.0f,
        .magneticRejection = 10.0f,
        .rejectionTimeout = 5.0f,
    };
    return settings;
}

#endif
