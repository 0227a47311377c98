/* ri_inventory_line.h — an inventory of n joints, 20 m apart, along one section of
 * 10 km + 20 m a joint, run by one train type, for the HTTP and cluster tests: identical joints
 * when same, else distinct dip depths (no two cases alike); speed_kmh is the section's speed;
 * extra ("" or members with a trailing comma, e.g. an "analysis" or a "callback") goes before
 * "joints". malloc'd. */
#ifndef RI_INVENTORY_LINE_H
#define RI_INVENTORY_LINE_H

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static inline char *ri_inventory_line(int n, int same, double speed_kmh, const char *extra)
{
    size_t cap = 1024 + strlen(extra) + (size_t)n * 200;
    char *b = malloc(cap);
    if (!b) {
        return NULL;
    }
    size_t at = (size_t)snprintf(
        b, cap,
        "{\"trains\": {\"ic\": {\"vehicles\": 8, \"axles_per_vehicle\": 4, \"vehicle\": "
        "{\"static_load_kn\": 75, \"unsprung_mass_kg\": 600, \"wheel_radius_m\": 0.46}}},"
        "\"sections\": [{\"id\": \"S1\", \"length_m\": %d, \"speed_kmh\": %g, "
        "\"traffic\": [{\"train\": \"ic\", \"day\": 4, \"evening\": 2, \"night\": 1}]}],"
        "%s\"joints\": [",
        10000 + 20 * n, speed_kmh, extra);
    for (int k = 0; k < n; k++) {
        at += (size_t)snprintf(b + at, cap - at,
                               "%s{\"id\": \"J%d\", \"section\": \"S1\", \"chainage_m\": %d, "
                               "\"joint\": {\"type\": \"dipped\", \"gap_mm\": 7, "
                               "\"height_difference_mm\": 1, \"dip_depth_mm\": %.2f, "
                               "\"dip_length_m\": 0.5}}",
                               k ? "," : "", k, 10 + 20 * k, same ? 5.0 : 2.0 + 0.01 * k);
    }
    snprintf(b + at, cap - at, "]}");
    return b;
}

#endif
