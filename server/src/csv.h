/* csv.h — CSV views of a prediction result {"model", "cases": [...]}.
 *
 * Tables (RFC 4180, header row, CRLF-free "\n" lines):
 *   "scalars"   one row per case: "case" then every scalar of the case object, by its
 *               dotted path (parameters.speed_kmh, solver.steps, ...); arrays of strings
 *               are joined with "; "; empty arrays are left out.
 *   <path>      an object holding numeric arrays (history, geometry, spectra, ...), in
 *               long format: one row per (case, index), a column per array.
 *   <path>      an array of objects (contact_loss): one row per (case, element).
 * Names are discovered from the document, so new outputs of the API layer appear without
 * a change here. */
#ifndef RID_CSV_H
#define RID_CSV_H

#include <jansson.h>
#include <stddef.h>

/* Renders table `name` of doc (borrowed). Returns a malloc'd string (caller frees) and its
 * length, or NULL if there is no such table. `tables` receives the comma-separated list of
 * available table names either way. */
char *rid_csv_render(const json_t *doc, const char *name, size_t *len, char *tables,
                     size_t tables_cap);

#endif
