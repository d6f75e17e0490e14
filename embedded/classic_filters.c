/*
 * Madgwick's and Mahony's updates (bench/classic_filters.h) as functions of their own object, for the report's
 * comparison (report.py: classic_update.c calls one of them per sample).
 */
#define CLASSIC_LINKAGE
#include "classic_filters.h"
