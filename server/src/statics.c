/* statics.c — the dashboard: GET / and the other non-API paths.
 * With --static-dir, read-only file serving confined to the realpath of the root: the
 * decoded URL must not contain "..", the resolved path must stay under the root, no path
 * component may start with '.', and what is opened (non-blocking) must be a regular file. MHD
 * streams it with sendfile (MHD_create_response_from_fd).
 * Without it, the copy compiled into the binary (dashboard.h), sent from static memory:
 * the pages, or, when the build had no npm, a page naming what is missing. The bundled
 * example network (/examples/inventory/..., from examples/ of the source tree, not from
 * dashboard/) is always the compiled-in copy, also with --static-dir. `GET /` asking
 * for JSON only (Accept: application/json) gets a small JSON index of the service instead.
 * These files carry no data, so they need no bearer token (a browser cannot send one when
 * it loads the page); every /v1 call the page makes does. */
#include <fcntl.h>
#include <limits.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include "dashboard.h"
#include "statics.h"

static const char *mime_of(const char *path)
{
    static const struct {
        const char *ext, *type;
    } t[] = {{".html", "text/html; charset=utf-8"},
             {".js", "text/javascript; charset=utf-8"},
             {".mjs", "text/javascript; charset=utf-8"},
             {".css", "text/css; charset=utf-8"},
             {".json", "application/json"},
             {".svg", "image/svg+xml"},
             {".png", "image/png"},
             {".ico", "image/x-icon"},
             {".txt", "text/plain; charset=utf-8"},
             {".csv", "text/csv; charset=utf-8"},
             {".map", "application/json"},
             {".woff2", "font/woff2"}};
    const char *dot = strrchr(path, '.');
    for (size_t i = 0; dot && i < sizeof t / sizeof t[0]; i++) {
        if (strcmp(dot, t[i].ext) == 0) {
            return t[i].type;
        }
    }
    return "application/octet-stream";
}

/* A path component starting with '.' (.git, .env, .htpasswd, ...): never served. */
static int has_dotfile(const char *path)
{
    for (const char *p = path; (p = strchr(p, '/')) != NULL; p++) {
        if (p[1] == '.') {
            return 1;
        }
    }
    return 0;
}

static enum MHD_Result index_json(rid_req *r)
{
    static const char doc[] =
        "{\"service\":\"railimpactd\",\"version\":\"" RI_VERSION "\","
        "\"links\":{\"openapi\":\"/openapi.json\",\"predictions\":\"/v1/predictions\","
        "\"predict\":\"/v1/predict\",\"presets\":\"/v1/presets\",\"health\":\"/healthz\","
        "\"ready\":\"/readyz\",\"metrics\":\"/metrics\"}}";
    return rid_respond(r, 200, "application/json", (char *)doc, sizeof doc - 1,
                       MHD_RESPMEM_PERSISTENT, NULL);
}

static enum MHD_Result not_found(rid_req *r)
{
    return rid_problem(r, 404, "Not Found", "", "no resource at %.200s", r->url);
}

/* An Accept header that names JSON and not HTML (a script, not a browser). */
static int wants_json(const rid_req *r)
{
    const char *a = MHD_lookup_connection_value(r->c, MHD_HEADER_KIND, MHD_HTTP_HEADER_ACCEPT);
    return a && strstr(a, "application/json") && !strstr(a, "text/html");
}

/* Adds the headers every dashboard file carries and queues resp (NULL: out of memory);
 * path names the file for its Content-Type. */
static enum MHD_Result send_file(rid_req *r, struct MHD_Response *resp, const char *path)
{
    if (!resp) {
        return MHD_NO;
    }
    MHD_add_response_header(resp, MHD_HTTP_HEADER_CONTENT_TYPE, mime_of(path));
    MHD_add_response_header(resp, "Cache-Control", "no-cache");
    rid_common_headers(resp, r, 1);
    return rid_queue(r, 200, resp);
}

static enum MHD_Result serve_embedded(rid_req *r, const char *rel)
{
    for (size_t i = 0; i < rid_dashboard_n_assets; i++) {
        const rid_asset *a = &rid_dashboard_assets[i];
        if (strcmp(a->path, rel) == 0) {
            /* MHD only reads persistent buffers; the cast drops no real const. */
            void *data = (void *)a->data;
            return send_file(
                r, MHD_create_response_from_buffer(a->len, data, MHD_RESPMEM_PERSISTENT),
                a->path);
        }
    }
    return not_found(r);
}

enum MHD_Result rid_statics_serve(rid_req *r)
{
    const rid_http *h = r->h;
    if (strcmp(r->url, "/") == 0 && wants_json(r)) {
        return index_json(r);
    }
    const char *rel = strcmp(r->url, "/") == 0 ? "/index.html" : r->url;
    if (h->static_root[0] == '\0' || strncmp(rel, "/examples/", 10) == 0) {
        return serve_embedded(r, rel);
    }
    if (strstr(rel, "..") || strlen(h->static_root) + strlen(rel) >= PATH_MAX) {
        return not_found(r);
    }
    char want[PATH_MAX], real[PATH_MAX];
    int w = snprintf(want, sizeof want, "%s%s", h->static_root, rel);
    if (w < 0 || (size_t)w >= sizeof want) {
        return not_found(r);
    }
    size_t n = strlen(h->static_root);
    if (!realpath(want, real) || strncmp(real, h->static_root, n) != 0 || real[n] != '/') {
        return not_found(r);
    }
    if (has_dotfile(rel) || has_dotfile(real + n)) {
        return not_found(r);
    }
    /* O_NONBLOCK: opening a FIFO for reading would otherwise block this HTTP thread until
     * a writer appears; only a regular file (fstat of what was opened) is served. */
    int fd = open(real, O_RDONLY | O_CLOEXEC | O_NONBLOCK | O_NOCTTY);
    struct stat st;
    if (fd < 0) {
        return not_found(r);
    }
    if (fstat(fd, &st) != 0 || !S_ISREG(st.st_mode)) {
        close(fd);
        return not_found(r);
    }
    struct MHD_Response *resp = MHD_create_response_from_fd((uint64_t)st.st_size, fd);
    if (!resp) {
        close(fd);
    }
    return send_file(r, resp, real);
}
