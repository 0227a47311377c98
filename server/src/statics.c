/* statics.c — read-only file serving confined to the realpath of --static-dir: the
 * decoded URL must not contain "..", the resolved path must stay under the root, no path
 * component may start with '.', and what is opened (non-blocking) must be a regular file. MHD
 * streams it with sendfile (MHD_create_response_from_fd). These files carry no data, so they
 * need no bearer token (a browser cannot send one when it loads the page); every /v1 call the
 * page makes does. */
#include <fcntl.h>
#include <limits.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include "statics.h"

int rid_statics_enabled(const rid_http *h)
{
    return h->static_root[0] != '\0';
}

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

enum MHD_Result rid_statics_serve(rid_req *r)
{
    const rid_http *h = r->h;
    if (!rid_statics_enabled(h)) {
        return strcmp(r->url, "/") == 0 ? index_json(r) : not_found(r);
    }
    const char *rel = strcmp(r->url, "/") == 0 ? "/index.html" : r->url;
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
        return MHD_NO;
    }
    MHD_add_response_header(resp, MHD_HTTP_HEADER_CONTENT_TYPE, mime_of(real));
    MHD_add_response_header(resp, "Cache-Control", "no-cache");
    rid_common_headers(resp, r, 1);
    return rid_queue(r, 200, resp);
}
