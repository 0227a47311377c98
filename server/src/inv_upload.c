/* inv_upload.c — see inv_upload.h.
 *
 * Design. A multipart body is split into its parts by libmicrohttpd's post processor
 * (MHD_create_post_processor) as it arrives, on the HTTP thread: that only copies bytes
 * into one buffer per known part, bounded in total by max_bytes. Everything slow —
 * reading the CSV / GeoJSON files and validating the network, by the same library calls
 * as the CLI (ri_inventory_parse_files, ri_inventory_parse_json) — runs later on the parse
 * pool in rid_inv_upload_parse. Messages name the uploaded file by the part's filename
 * (e.g. "joints.csv: row 3, column gap_mm: ..."), or by the part name when none was sent.
 *
 * Parts: joints, sections (files, required), traffic (file; optional when the sections
 * GeoJSON carries traffic), options (JSON object: trains, periods, ranking, analysis),
 * callback_url (text). Any other part is refused (422 naming it) so that a misspelt
 * name cannot silently drop a file. The JSON body's top-level "callback" member
 * ({"url": ...}, CALLBACKS.md) is taken out before the inventory parser sees it. */
#include "inv_upload.h"

#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>

#include "callback.h"
#include "strbuf.h"

enum { P_JOINTS = 0, P_SECTIONS, P_TRAFFIC, P_OPTIONS, P_CALLBACK, P_COUNT };

static const char *const part_names[P_COUNT] = {"joints", "sections", "traffic", "options",
                                                "callback_url"};

typedef struct part {
    rid_strbuf data;
    char filename[128];
    int seen;
} part;

struct rid_inv_upload {
    struct MHD_PostProcessor *pp;
    part parts[P_COUNT];
    size_t bytes, max_bytes;
    int too_big, malformed;
    char unknown[64]; /* the first unknown part's name */
};

int rid_inv_upload_is_multipart(const char *ct)
{
    while (ct && *ct == ' ') {
        ct++;
    }
    return ct && strncasecmp(ct, "multipart/form-data", strlen("multipart/form-data")) == 0;
}

static enum MHD_Result on_part(void *cls, enum MHD_ValueKind kind, const char *key,
                               const char *filename, const char *content_type,
                               const char *transfer_encoding, const char *data, uint64_t off,
                               size_t size)
{
    rid_inv_upload *u = cls;
    (void)kind;
    (void)content_type;
    (void)transfer_encoding;
    (void)off;
    size_t k = 0;
    while (k < P_COUNT && strcmp(key, part_names[k]) != 0) {
        k++;
    }
    if (k == P_COUNT) {
        if (!u->unknown[0]) {
            snprintf(u->unknown, sizeof u->unknown, "%s", key);
        }
        return MHD_YES;
    }
    part *p = &u->parts[k];
    if (!p->seen) {
        p->seen = 1;
        snprintf(p->filename, sizeof p->filename, "%s", filename && *filename ? filename : key);
    }
    if (size > u->max_bytes - u->bytes) {
        u->too_big = 1;
        return MHD_NO;
    }
    u->bytes += size;
    sb_append(&p->data, data, size);
    return p->data.failed ? MHD_NO : MHD_YES;
}

rid_inv_upload *rid_inv_upload_new(struct MHD_Connection *c, size_t max_bytes)
{
    rid_inv_upload *u = calloc(1, sizeof *u);
    if (!u) {
        return NULL;
    }
    u->max_bytes = max_bytes;
    u->pp = MHD_create_post_processor(c, (size_t)64 * 1024, on_part, u);
    if (!u->pp) {
        free(u);
        return NULL;
    }
    return u;
}

void rid_inv_upload_feed(rid_inv_upload *u, const char *data, size_t n)
{
    if (u->pp && !u->too_big && !u->malformed && MHD_post_process(u->pp, data, n) != MHD_YES) {
        u->malformed = !u->too_big;
    }
}

int rid_inv_upload_too_big(const rid_inv_upload *u)
{
    return u->too_big;
}

static void destroy_pp(rid_inv_upload *u)
{
    if (u->pp && MHD_destroy_post_processor(u->pp) != MHD_YES && !u->too_big) {
        u->malformed = 1; /* the body ended inside a part */
    }
    u->pp = NULL;
}

void rid_inv_upload_free(rid_inv_upload **pu)
{
    rid_inv_upload *u = *pu;
    if (!u) {
        return;
    }
    destroy_pp(u);
    for (size_t k = 0; k < P_COUNT; k++) {
        sb_free(&u->parts[k].data);
    }
    free(u);
    *pu = NULL;
}

__attribute__((format(printf, 4, 5))) static int fail(ri_api_problem *pb, int status,
                                                      const char *pointer, const char *fmt, ...)
{
    static const char *const titles[] = {"Invalid request", "Content Too Large", "Error"};
    memset(pb, 0, sizeof *pb);
    pb->status = status;
    snprintf(pb->title, sizeof pb->title, "%s",
             titles[status == 422 ? 0 : (status == 413 ? 1 : 2)]);
    snprintf(pb->pointer, sizeof pb->pointer, "%s", pointer);
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(pb->detail, sizeof pb->detail, fmt, ap);
    va_end(ap);
    return -1;
}

/* The "callback" member of a JSON submission (removed from root): its url, or NULL. Its
 * shape is checked as a prediction job's (callback.c; unknown members refused); whether the
 * URL is allowed, by the caller (rid_callback_url). */
static int take_callback(json_t *root, char **url, ri_api_problem *pb)
{
    const json_t *cb = json_object_get(root, "callback");
    const char *u;
    if (!cb) {
        return 0;
    }
    if (rid_callback_member_url(cb, &u, pb) != 0) {
        return -1;
    }
    *url = strdup(u);
    json_object_del(root, "callback");
    return *url ? 0 : fail(pb, 500, "", "out of memory");
}

static int parse_json_body(const char *body, size_t len, ri_inventory **out, char **url,
                           ri_api_problem *pb)
{
    static const char name[] = "inventory.json";
    json_error_t err;
    json_t *root = json_loadb(body, len, JSON_REJECT_DUPLICATES, &err);
    if (!json_is_object(root)) {
        json_decref(root); /* the parser says what is wrong with the text */
        return ri_inventory_parse(body, len, name, out, pb);
    }
    int rc = take_callback(root, url, pb);
    rc = rc ? rc : ri_inventory_parse_json(root, name, out, pb);
    json_decref(root);
    return rc;
}

static ri_inventory_file file_of(const part *p)
{
    return (ri_inventory_file){p->filename, p->data.data ? p->data.data : "", p->data.len};
}

static int parse_options(const part *p, json_t **options, ri_api_problem *pb)
{
    if (!p->seen) {
        return 0;
    }
    json_error_t err;
    json_t *o =
        json_loadb(p->data.data ? p->data.data : "", p->data.len, JSON_REJECT_DUPLICATES, &err);
    if (!json_is_object(o)) {
        const int parsed = o != NULL;
        json_decref(o);
        return fail(pb, 422, "/options", "%s: line %d: %s", p->filename, err.line,
                    parsed ? "the options must be a JSON object" : err.text);
    }
    *options = o;
    return 0;
}

static int parse_multipart(rid_inv_upload *u, ri_inventory **out, char **url,
                           ri_api_problem *pb)
{
    destroy_pp(u);
    if (u->too_big) {
        return fail(pb, 413, "", "the uploaded files exceed --max-inventory-bytes = %zu bytes",
                    u->max_bytes);
    }
    if (u->malformed) {
        return fail(pb, 422, "", "the multipart/form-data body is malformed or truncated");
    }
    if (u->unknown[0]) {
        return fail(pb, 422, "/",
                    "unknown form part \"%s\" (known: joints, sections, traffic, "
                    "options, callback_url)",
                    u->unknown);
    }
    for (size_t k = P_JOINTS; k <= P_SECTIONS; k++) {
        if (!u->parts[k].seen) {
            return fail(pb, 422, "/", "the upload has no part \"%s\" (a file, required)",
                        part_names[k]);
        }
    }
    const part *cb = &u->parts[P_CALLBACK];
    if (cb->seen) {
        *url = strndup(cb->data.data ? cb->data.data : "", cb->data.len);
        if (!*url) {
            return fail(pb, 500, "", "out of memory");
        }
    }
    json_t *options = NULL;
    if (parse_options(&u->parts[P_OPTIONS], &options, pb) != 0) {
        return -1;
    }
    const ri_inventory_file j = file_of(&u->parts[P_JOINTS]);
    const ri_inventory_file s = file_of(&u->parts[P_SECTIONS]);
    const ri_inventory_file t = file_of(&u->parts[P_TRAFFIC]);
    const int rc = ri_inventory_parse_files(&j, &s, u->parts[P_TRAFFIC].seen ? &t : NULL,
                                            options, out, pb);
    json_decref(options);
    return rc;
}

int rid_inv_upload_parse(rid_inv_upload *u, const char *body, size_t len, ri_inventory **out,
                         char **callback_url, ri_api_problem *pb)
{
    *out = NULL;
    *callback_url = NULL;
    const int rc = u ? parse_multipart(u, out, callback_url, pb)
                     : parse_json_body(body ? body : "", len, out, callback_url, pb);
    if (rc != 0) {
        free(*callback_url);
        *callback_url = NULL;
    }
    return rc;
}
