/* dashboard.h — the dashboard's files compiled into railimpactd (dashboard_embed.c, written
 * at build time by server/embed.cmake from dashboard/ and its npm packages). Served at / and
 * /<path> when railimpactd runs without --static-dir (statics.c). When the npm packages
 * could not be had, the table holds one /index.html saying what is missing. */
#ifndef RID_DASHBOARD_H
#define RID_DASHBOARD_H

#include <stddef.h>

typedef struct rid_asset {
    const char *path; /* URL path, "/index.html", "/js/app.js", ... */
    const char *data; /* static storage, NUL-terminated */
    size_t len;       /* bytes, without the NUL */
} rid_asset;

extern const rid_asset rid_dashboard_assets[];
extern const size_t rid_dashboard_n_assets;
/* 1 when the page and every npm file it loads are embedded, 0 for the "missing" page. */
extern const int rid_dashboard_complete;

#endif
