/* http_harness.c — see http_harness.h. The daemon's stdout is a pipe read with poll() up
 * to a deadline; its stderr is inherited so ctest shows the daemon's log on failure. */
#include "http_harness.h"

#include <arpa/inet.h>
#include <curl/curl.h>
#include <dirent.h>
#include <errno.h>
#include <netinet/in.h>
#include <poll.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>
#include <sys/prctl.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

#include "../common/ri_growbuf.h"

#define START_TIMEOUT_MS 20000

static double now_s(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

static int read_port(int fd, unsigned *port)
{
    char line[256];
    size_t n = 0;
    double end = now_s() + START_TIMEOUT_MS / 1000.0;
    while (n + 1 < sizeof line && now_s() < end) {
        struct pollfd p = {fd, POLLIN, 0};
        if (poll(&p, 1, 200) <= 0) {
            continue;
        }
        ssize_t k = read(fd, line + n, 1);
        if (k <= 0) {
            return -1;
        }
        if (line[n] == '\n') {
            break;
        }
        n++;
    }
    line[n] = '\0';
    const char *colon = strrchr(line, ':');
    if (strncmp(line, "listening on ", 13) != 0 || !colon) {
        return -1;
    }
    *port = (unsigned)strtoul(colon + 1, NULL, 10);
    return *port ? 0 : -1;
}

/* Forks RID_DAEMON_PATH --listen 127.0.0.1 --port 0 args...; its stdout goes to out_fd and,
 * when err_fd >= 0, its stderr to err_fd. */
static pid_t spawn(const char *const *args, int out_fd, int err_fd, int close_fd)
{
    const char *argv[64];
    size_t k = 0;
    const char *daemon = getenv("RI_TEST_DAEMON"); /* NOLINT(concurrency-mt-unsafe) */
    argv[k++] = daemon && *daemon ? daemon : RID_DAEMON_PATH;
    argv[k++] = "--listen";
    argv[k++] = "127.0.0.1";
    argv[k++] = "--port";
    argv[k++] = "0";
    for (size_t i = 0; args && args[i] && k < 63; i++) {
        argv[k++] = args[i];
    }
    argv[k] = NULL;
    fflush(NULL);
    pid_t pid = fork();
    if (pid == 0) {
        /* a test that fails before its ht_stop must not leave the daemon holding ctest's
         * output pipe (ctest then waits for it until its timeout) */
        prctl(PR_SET_PDEATHSIG, SIGKILL);
        dup2(out_fd, STDOUT_FILENO);
        if (err_fd >= 0) {
            dup2(err_fd, STDERR_FILENO);
        }
        close(close_fd);
        close(out_fd);
        execv(argv[0], (char *const *)argv);
        _exit(127);
    }
    return pid;
}

int ht_start(ht_daemon *d, const char *const *args)
{
    int fds[2];
    if (pipe(fds) != 0) {
        return -1;
    }
    pid_t pid = spawn(args, fds[1], -1, fds[0]);
    close(fds[1]);
    if (pid < 0) {
        close(fds[0]);
        return -1;
    }
    d->pid = pid;
    int rc = read_port(fds[0], &d->port);
    close(fds[0]);
    if (rc != 0) {
        ht_stop(d, SIGKILL, 5);
        return -1;
    }
    snprintf(d->base, sizeof d->base, "http://127.0.0.1:%u", d->port);
    return 0;
}

int ht_run_exit(const char *const *args, double timeout_s, char *out, size_t n)
{
    int fds[2];
    if (n == 0 || pipe(fds) != 0) {
        return -1;
    }
    pid_t pid = spawn(args, fds[1], fds[1], fds[0]);
    close(fds[1]);
    size_t k = 0;
    double end = now_s() + timeout_s;
    while (pid > 0 && now_s() < end) { /* until EOF: the daemon (and its output) ended */
        struct pollfd p = {fds[0], POLLIN, 0};
        if (poll(&p, 1, 100) <= 0) {
            continue;
        }
        char tmp[512];
        ssize_t got = read(fds[0], tmp, sizeof tmp);
        if (got <= 0) {
            break;
        }
        size_t m = (size_t)got < n - 1 - k ? (size_t)got : n - 1 - k;
        memcpy(out + k, tmp, m);
        k += m;
    }
    out[k] = '\0';
    close(fds[0]);
    ht_daemon d = {.pid = pid};
    return pid > 0 ? ht_stop(&d, 0, end - now_s() > 1 ? end - now_s() : 1) : -1;
}

int ht_stop(ht_daemon *d, int sig, double timeout_s)
{
    int status = 0;
    if (d->pid <= 0) {
        return -1;
    }
    if (sig) {
        kill(d->pid, sig);
    }
    double end = now_s() + timeout_s;
    for (;;) {
        pid_t w = waitpid(d->pid, &status, WNOHANG);
        if (w == d->pid) {
            break;
        }
        if (now_s() > end) {
            kill(d->pid, SIGKILL);
            waitpid(d->pid, &status, 0);
            d->pid = 0;
            return -1;
        }
        const struct timespec ts = {0, 20L * 1000 * 1000};
        nanosleep(&ts, NULL);
    }
    d->pid = 0;
    return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

typedef struct buf {
    char *p;
    size_t n, cap;
} buf;

static size_t on_data(char *ptr, size_t size, size_t nmemb, void *ud)
{
    buf *b = ud;
    return ri_growbuf_append(&b->p, &b->n, &b->cap, ptr, size * nmemb);
}

typedef struct src {
    const char *p;
    size_t left;
} src;

static size_t on_read(char *ptr, size_t size, size_t nmemb, void *ud)
{
    src *s = ud;
    size_t n = size * nmemb;
    if (n > s->left) {
        n = s->left;
    }
    if (n > 65536) {
        n = 65536;
    }
    memcpy(ptr, s->p, n);
    s->p += n;
    s->left -= n;
    return n;
}

int ht_request(const ht_daemon *d, const char *method, const char *path,
               const char *const *headers, const char *body, size_t len, unsigned flags,
               ht_resp *out)
{
    char url[512];
    buf b = {NULL, 0, 0}, h = {NULL, 0, 0};
    src s = {body, len};
    struct curl_slist *hl = NULL;
    memset(out, 0, sizeof *out);
    snprintf(url, sizeof url, "%s%s", d->base, path);
    CURL *c = curl_easy_init();
    if (!c) {
        return -1;
    }
    curl_easy_setopt(c, CURLOPT_URL, url);
    curl_easy_setopt(c, CURLOPT_NOSIGNAL, 1L);
    curl_easy_setopt(c, CURLOPT_TIMEOUT, 120L);
    curl_easy_setopt(c, CURLOPT_CONNECTTIMEOUT, 10L);
    curl_easy_setopt(c, CURLOPT_NOPROXY, "*");
    curl_easy_setopt(c, CURLOPT_WRITEFUNCTION, on_data);
    curl_easy_setopt(c, CURLOPT_WRITEDATA, &b);
    curl_easy_setopt(c, CURLOPT_HEADERFUNCTION, on_data);
    curl_easy_setopt(c, CURLOPT_HEADERDATA, &h);
    for (size_t i = 0; headers && headers[i]; i++) {
        hl = curl_slist_append(hl, headers[i]);
    }
    if (flags & HT_EXPECT) {
        hl = curl_slist_append(hl, "Expect: 100-continue");
    }
    if (flags & HT_NO_EXPECT) {
        hl = curl_slist_append(hl, "Expect:");
    }
    if (flags & HT_CHUNKED) {
        hl = curl_slist_append(hl, "Transfer-Encoding: chunked");
    }
    if (strcmp(method, "HEAD") == 0) {
        curl_easy_setopt(c, CURLOPT_NOBODY, 1L);
    } else if (body && (flags & HT_CHUNKED)) {
        curl_easy_setopt(c, CURLOPT_POST, 1L);
        curl_easy_setopt(c, CURLOPT_READFUNCTION, on_read);
        curl_easy_setopt(c, CURLOPT_READDATA, &s);
    } else if (body) {
        curl_easy_setopt(c, CURLOPT_POSTFIELDS, body);
        curl_easy_setopt(c, CURLOPT_POSTFIELDSIZE_LARGE, (curl_off_t)len);
    }
    if (strcmp(method, "GET") != 0 && strcmp(method, "HEAD") != 0 &&
        !(strcmp(method, "POST") == 0 && body)) {
        curl_easy_setopt(c, CURLOPT_CUSTOMREQUEST, method);
    }
    curl_easy_setopt(c, CURLOPT_HTTPHEADER, hl);
    curl_easy_perform(c); /* a send error after an early answer still leaves the answer */
    curl_easy_getinfo(c, CURLINFO_RESPONSE_CODE, &out->status);
    curl_slist_free_all(hl);
    curl_easy_cleanup(c);
    out->body = b.p ? b.p : calloc(1, 1);
    out->len = b.n;
    out->headers = h.p ? h.p : calloc(1, 1);
    return out->status ? 0 : -1;
}

void ht_resp_free(ht_resp *r)
{
    free(r->body);
    free(r->headers);
    memset(r, 0, sizeof *r);
}

int ht_header(const ht_resp *r, const char *name, char *out, size_t n)
{
    size_t k = strlen(name);
    const char *last = NULL;
    for (const char *p = r->headers; p && *p;) { /* the last header block wins (100) */
        if (strncasecmp(p, name, k) == 0 && p[k] == ':') {
            last = p + k + 1;
        }
        const char *nl = strchr(p, '\n');
        p = nl ? nl + 1 : NULL;
    }
    if (!last) {
        return -1;
    }
    while (*last == ' ') {
        last++;
    }
    size_t m = strcspn(last, "\r\n");
    if (m >= n) {
        m = n - 1;
    }
    memcpy(out, last, m);
    out[m] = '\0';
    return 0;
}

json_t *ht_json(const ht_resp *r)
{
    json_error_t e;
    return json_loadb(r->body, r->len, 0, &e);
}

int ht_post_json(const ht_daemon *d, const char *path, const char *body, ht_resp *out)
{
    const char *h[] = {"Content-Type: application/json", NULL};
    return ht_request(d, "POST", path, h, body, strlen(body), 0, out);
}

char *ht_submit(const ht_daemon *d, const char *body)
{
    ht_resp r;
    char *id = NULL;
    if (ht_post_json(d, "/v1/predictions", body, &r) == 0 && r.status == 202) {
        json_t *j = ht_json(&r);
        const char *s = json_string_value(json_object_get(j, "id"));
        id = s ? strdup(s) : NULL;
        json_decref(j);
    }
    ht_resp_free(&r);
    return id;
}

char *ht_read_file(const char *path, size_t *len)
{
    FILE *f = fopen(path, "rb");
    if (!f) {
        return NULL;
    }
    buf b = {NULL, 0, 0};
    char tmp[65536];
    size_t n;
    while ((n = fread(tmp, 1, sizeof tmp, f)) > 0) {
        if (on_data(tmp, 1, n, &b) != n) {
            break;
        }
    }
    fclose(f);
    if (len) {
        *len = b.n;
    }
    return b.p ? b.p : calloc(1, 1);
}

json_t *ht_wait_final(const ht_daemon *d, const char *id, int tries)
{
    char path[128];
    snprintf(path, sizeof path, "/v1/predictions/%s?wait_s=5", id);
    for (int i = 0; i < tries; i++) {
        ht_resp r;
        if (ht_request(d, "GET", path, NULL, NULL, 0, 0, &r) != 0 || r.status != 200) {
            ht_resp_free(&r);
            return NULL;
        }
        json_t *j = ht_json(&r);
        ht_resp_free(&r);
        const char *st = json_string_value(json_object_get(j, "status"));
        if (st && (!strcmp(st, "done") || !strcmp(st, "failed") || !strcmp(st, "cancelled"))) {
            return j;
        }
        json_decref(j);
    }
    return NULL;
}

int ht_connect(const ht_daemon *d, const char *from_ip, double timeout_s)
{
    struct sockaddr_in a = {.sin_family = AF_INET, .sin_port = htons((uint16_t)d->port)};
    struct sockaddr_in from = {.sin_family = AF_INET};
    const time_t whole = (time_t)timeout_s;
    struct timeval tv = {whole, (suseconds_t)((timeout_s - (double)whole) * 1e6)};
    int fd = socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC, 0);
    inet_pton(AF_INET, "127.0.0.1", &a.sin_addr);
    if (fd < 0 ||
        (from_ip && (inet_pton(AF_INET, from_ip, &from.sin_addr) != 1 ||
                     bind(fd, (struct sockaddr *)&from, sizeof from) != 0)) ||
        setsockopt(fd, SOL_SOCKET, SO_RCVTIMEO, &tv, sizeof tv) != 0 ||
        setsockopt(fd, SOL_SOCKET, SO_SNDTIMEO, &tv, sizeof tv) != 0 ||
        connect(fd, (struct sockaddr *)&a, sizeof a) != 0) {
        if (fd >= 0) {
            close(fd);
        }
        return -1;
    }
    return fd;
}

/* Splits "HTTP/1.1 NNN ...\r\nheaders\r\n\r\nbody" into out. */
static int split_response(buf *b, ht_resp *out)
{
    memset(out, 0, sizeof *out);
    char *p = b->p ? b->p : calloc(1, 1);
    char *end = p ? strstr(p, "\r\n\r\n") : NULL;
    if (!p || strncmp(p, "HTTP/1.", 7) != 0 || strlen(p) < 12 || !end) {
        out->headers = p;
        out->body = calloc(1, 1);
        return -1;
    }
    out->status = strtol(p + 9, NULL, 10);
    size_t hlen = (size_t)(end - p) + 4;
    out->len = b->n - hlen;
    out->body = malloc(out->len + 1);
    if (out->body) {
        memcpy(out->body, end + 4, out->len);
        out->body[out->len] = '\0';
    }
    end[2] = '\0';
    out->headers = p;
    return out->body ? 0 : -1;
}

int ht_raw(const ht_daemon *d, const char *req, size_t n, double timeout_s, ht_resp *out)
{
    buf b = {NULL, 0, 0};
    int fd = ht_connect(d, NULL, timeout_s);
    double end = now_s() + timeout_s;
    if (fd >= 0 && send(fd, req, n, MSG_NOSIGNAL) == (ssize_t)n) {
        char tmp[4096];
        ssize_t got;
        while (now_s() < end && (got = recv(fd, tmp, sizeof tmp, 0)) > 0) {
            if (on_data(tmp, 1, (size_t)got, &b) != (size_t)got) {
                break;
            }
        }
    }
    if (fd >= 0) {
        close(fd);
    }
    return split_response(&b, out);
}

double ht_now(void)
{
    return now_s();
}

/* The entries of dir for which keep(dir, name, ctx) writes a text (returns 1): their count, and
 * the first one's text into first; -1 if dir cannot be read. */
typedef int (*entry_keep)(const char *dir, const char *name, const char *ctx, char *text,
                          size_t n);

static int scan_dir(const char *dir, entry_keep keep, const char *ctx, char *first, size_t n)
{
    DIR *dp = opendir(dir);
    first[0] = '\0';
    if (!dp) {
        return -1;
    }
    int count = 0;
    char text[600];
    const struct dirent *e;
    while ((e = readdir(dp)) != NULL) { /* NOLINT(concurrency-mt-unsafe): dp is ours */
        if (keep(dir, e->d_name, ctx, text, sizeof text) && count++ == 0) {
            snprintf(first, n, "%s", text);
        }
    }
    closedir(dp);
    return count;
}

/* A descriptor of /proc/PID/fd whose target is under the directory under. */
static int fd_under(const char *fds, const char *name, const char *under, char *text, size_t n)
{
    char link[600];
    snprintf(link, sizeof link, "%s/%s", fds, name);
    const ssize_t k = readlink(link, text, n - 1);
    if (k <= 0) {
        return 0;
    }
    text[k] = '\0';
    return strncmp(text, under, strlen(under)) == 0 && text[strlen(under)] == '/';
}

static int not_dot(const char *dir, const char *name, const char *ctx, char *text, size_t n)
{
    (void)dir;
    (void)ctx;
    snprintf(text, n, "%s", name);
    return strcmp(name, ".") != 0 && strcmp(name, "..") != 0;
}

int ht_open_under(const ht_daemon *d, const char *dir, char *first, size_t n)
{
    char fds[64];
    snprintf(fds, sizeof fds, "/proc/%d/fd", (int)d->pid);
    return scan_dir(fds, fd_under, dir, first, n);
}

int ht_dir_entries(const char *dir, char *first, size_t n)
{
    return scan_dir(dir, not_dot, NULL, first, n);
}
