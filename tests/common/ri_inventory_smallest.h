/* ri_inventory_smallest.h — the smallest inventory of issue 8, exactly as written there
 * ("must work as written"), shared by the library test (tests/unit/test_inventory.c) and the
 * HTTP test (tests/http/test_http_inventory.c). */
#ifndef RI_INVENTORY_SMALLEST_H
#define RI_INVENTORY_SMALLEST_H

#define RI_INVENTORY_SMALLEST                                                                  \
    "{\"trains\": {\"ic\": {\"vehicles\": 8, \"axles_per_vehicle\": 4,"                        \
    " \"vehicle\": {\"static_load_kn\": 75, \"unsprung_mass_kg\": 600, \"wheel_radius_m\": "   \
    "0.46}}},"                                                                                 \
    " \"sections\": [{\"id\": \"S1\", \"length_m\": 1000, \"speed_kmh\": 120,"                 \
    " \"traffic\": [{\"train\": \"ic\", \"day\": 4, \"evening\": 2, \"night\": 1}]}],"         \
    " \"joints\": [{\"id\": \"J1\", \"section\": \"S1\", \"chainage_m\": 120,"                 \
    " \"joint\": {\"type\": \"dipped\", \"gap_mm\": 7, \"height_difference_mm\": 1, "          \
    "\"dip_depth_mm\": 10, \"dip_length_m\": 0.5}}]}"

#endif
