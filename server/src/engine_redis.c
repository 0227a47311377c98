/* engine_redis.c — the Redis Streams job engine (--queue redis://HOST:PORT[/DB]).
 *
 * Design. Redis holds everything a job is; a replica holds only connections, waiters and
 * the case it is computing, so any replica answers for any job and a dead replica loses
 * nothing that was acknowledged. Key layout (docs/cluster.md):
 *   ri:job:{id}   hash: body (the request JSON, until final), total, listed, state, done,
 *                 finished, running, cancel, halt, problem, started, result, att:{i},
 *                 callback (the completion callback's status member, callback.c)
 *   ri:res:{id}   hash: case index -> case JSON ("" for a case failed or skipped)
 *   ri:cases      stream, one entry {job, case} per case; consumer group ri:workers
 *   ri:finished   zset id -> time finished (listed jobs; count/bytes/age retention)
 *   ri:fbytes     hash id -> result bytes (the retention by bytes)
 *   channels ri:final (job id, when a job is final) and ri:cancel (job id, on DELETE or
 *   when one of its cases failed: the other cases stop)
 * Every multi-key step is one Lua script (atomic): submit (job hash + all stream entries),
 * pickup (attempt count, queued -> running, body), store (HSETNX of the case result: a
 * second result for a case changes nothing and counts nothing; then XACK+XDEL unless the
 * job is complete), finalise (state, result, retention, PUBLISH, XACK+XDEL) and cancel.
 *  - Workers: one hiredis context each (contexts are not thread-safe). A busy worker makes
 *    one round trip per case: the step script stores the previous outcome and reads and
 *    picks up the next entry. XAUTOCLAIM (at most twice a second) takes over entries idle
 *    longer than the visibility timeout (a live worker refreshes the idle time of its
 *    entry from the stop callback); an idle worker waits in XREADGROUP BLOCK. A case picked
 *    up more than max_deliveries times is failed without running it (a poison case).
 *  - The worker whose store makes the job complete (every case stored, or a failure /
 *    cancel with no case left in flight) assembles the result from ri:res exactly as the
 *    memory engine does (ri_api_response over the case objects), then finalises. If it
 *    dies first, its entry stays pending, is claimed, and the claimer finalises.
 *  - HTTP side: a small pool of contexts under a mutex. Waiters are a local list woken by
 *    a subscriber thread (SUBSCRIBE ri:final ri:cancel; the cancel channel also stops the
 *    local workers' cases of that job) and by a timer thread for deadlines, which also
 *    PINGs Redis every second (RTT gauge, readiness).
 *  - Redis unreachable: every call fails fast (connect/command timeout), the context is
 *    dropped and retried with exponential backoff; submit answers RID_SUBMIT_UNAVAILABLE.
 *  - Drain: stop reading; cases in hand get the drain time, then are stopped and handed
 *    back (attempt not counted, idle time set huge so another replica claims at once).
 *  - Inventories (issue 8; inv_* of the engine type): an inventory is a job (kind
 *    'inventory') whose stream entries are chunks of its cases (chunk_cases): its body is
 *    the inventory's JSON form, a worker computes a chunk's cases with the library's
 *    ri_inventory_cases_run (parsed inventory and a case cache kept per worker while its
 *    entries are of that inventory) and stores the chunk's case records (binary) with the
 *    same HSETNX store, whose counters add the chunk's cases, cache hits and simulated cases
 *    once. The worker whose store completes it builds the result from the records in case
 *    order (ri_inventory_result_from_records: the embedded engine's tables, byte for byte),
 *    stores the summary as the result and keeps body and records for the tables (expiring
 *    with the job, retained on ri:ifinished by --inventory-retain-count). Any replica serves
 *    the tables from a result it holds (the N_DONE most recent: built at completion, or from
 *    Redis on first use, on the parse pool); its callback document is rendered by
 *    inventories.c's rid_inv_status_render.
 *  - Callbacks: the finalise script leases a job's callback delivery to the replica that
 *    made it final (ri:cbq: id -> lease expiry; ri:cbowner: id -> HOST-PID); the timer renews
 *    the leases of the deliveries this replica holds (held[]) once a second and takes over,
 *    in one script, any lease that ran out (its holder died): the delivery is resumed here
 *    from the stored member (callback.c's rid_callbacks_resume: attempts numbered on). The
 *    store of a delivered / failed state drops the lease. At least once, not exactly once.
 * Handles (rid_job here) are small reference-counted {id,total} records; state is always
 * read from Redis. */
#include "engine.h"
#include "inventories.h"

#include <hiredis/hiredis.h>
#include <poll.h>
#include <pthread.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

#define STREAM "ri:cases"
#define GROUP "ri:workers"
#define N_HTTP_CONNS 4
#define UNLISTED_TTL_S 600
#define N_SCRIPTS 16

/* ---- Lua scripts (KEYS/ARGV documented at each) ------------------------------------- */

/* KEYS: job, stream. ARGV: id, body, total, listed, max stream length, callback ('' none),
 * then name/value pairs of further fields (an inventory's kind, chunk, cases, ...).
 * 1 ok (also when the job exists: a resent submit), 0 full. */
static const char lua_submit[] =
    "if redis.call('EXISTS', KEYS[1]) == 1 then return 1 end\n"
    "if redis.call('XLEN', KEYS[2]) + tonumber(ARGV[3]) > tonumber(ARGV[5]) then return 0 end\n"
    "local t = redis.call('TIME')\n"
    "redis.call('HSET', KEYS[1], 'body', ARGV[2], 'total', ARGV[3], 'listed', ARGV[4],\n"
    "  'state', 'queued', 'done', 0, 'finished', 0, 'running', 0, 'cancel', 0, 'halt', 0,\n"
    "  'accepted', t[1] * 1000 + math.floor(t[2] / 1000))\n"
    "if ARGV[6] ~= '' then redis.call('HSET', KEYS[1], 'callback', ARGV[6]) end\n"
    "for i = 7, #ARGV - 1, 2 do redis.call('HSET', KEYS[1], ARGV[i], ARGV[i + 1]) end\n"
    "for i = 0, tonumber(ARGV[3]) - 1 do\n"
    "  redis.call('XADD', KEYS[2], '*', 'job', ARGV[1], 'case', i)\n"
    "end\n"
    "return 1\n";

/* pickup(job key, res key, case index, want body '0'/'1'): one delivery of a case (of an
 * inventory: of a chunk of its cases). Returns {'gone'|'final'|'stored'} or {'run',
 * attempt, cancel, halt, elapsed_s, body, kind ('' or 'inventory'), chunk ('' or cases per
 * chunk), name (an inventory's main file name)}. */
#define LUA_FN_PICKUP                                                                          \
    "local function pickup(jk, rk, idx, want)\n"                                               \
    "  local s = redis.call('HMGET', jk, 'state', 'cancel', 'halt', 'started', 'kind', "       \
    "'chunk', 'name')\n"                                                                       \
    "  if not s[1] then return {'gone'} end\n"                                                 \
    "  if s[1] ~= 'queued' and s[1] ~= 'running' then return {'final'} end\n"                  \
    "  if redis.call('HEXISTS', rk, idx) == 1 then return {'stored'} end\n"                    \
    "  local att = redis.call('HINCRBY', jk, 'att:' .. idx, 1)\n"                              \
    "  if att == 1 then redis.call('HINCRBY', jk, 'running', 1) end\n"                         \
    "  local t = redis.call('TIME')\n"                                                         \
    "  local now = tonumber(t[1]) + tonumber(t[2]) / 1e6\n"                                    \
    "  if s[1] == 'queued' then\n"                                                             \
    "    redis.call('HSET', jk, 'state', 'running', 'started', tostring(now))\n"               \
    "    s[4] = tostring(now)\n"                                                               \
    "  end\n"                                                                                  \
    "  local body = ''\n"                                                                      \
    "  if want == '1' then body = redis.call('HGET', jk, 'body') end\n"                        \
    "  return {'run', att, s[2], s[3], tostring(now - tonumber(s[4])), body, s[5] or '',\n"    \
    "    s[6] or '', s[7] or ''}\n"                                                            \
    "end\n"

/* store(job key, res key, case index, kind ok|fail|skip|none, payload (case JSON, problem
 * JSON, or an inventory chunk's case records), entry id, counters ("field n field n ...":
 * added to the job's fields with the first store only, e.g. an inventory chunk's cases and
 * cache hits)): the outcome of a case, once (HSETNX). Returns {complete, first store};
 * acks the entry unless the job is complete (the finaliser acks it then). */
#define LUA_FN_STORE                                                                           \
    "local function store(jk, rk, idx, kind, payload, entry, cnt)\n"                           \
    "  local first = 0\n"                                                                      \
    "  local st = redis.call('HGET', jk, 'state')\n"                                           \
    "  local live = st == 'queued' or st == 'running'\n"                                       \
    "  if live and kind ~= 'none' then\n"                                                      \
    "    local v = ''\n"                                                                       \
    "    if kind == 'ok' then v = payload end\n"                                               \
    "    if redis.call('HSETNX', rk, idx, v) == 1 then\n"                                      \
    "      first = 1\n"                                                                        \
    "      redis.call('HINCRBY', jk, 'running', -1)\n"                                         \
    "      redis.call('HINCRBY', jk, 'finished', 1)\n"                                         \
    "      if kind == 'ok' then redis.call('HINCRBY', jk, 'done', 1) end\n"                    \
    "      local f = nil\n"                                                                    \
    "      for w in string.gmatch(cnt or '', '%S+') do\n"                                      \
    "        if f then redis.call('HINCRBY', jk, f, tonumber(w)); f = nil else f = w end\n"    \
    "      end\n"                                                                              \
    "      if kind == 'fail' and redis.call('HSETNX', jk, 'problem', payload) == 1 then\n"     \
    "        redis.call('HSET', jk, 'halt', 1)\n"                                              \
    "        redis.call('PUBLISH', 'ri:cancel', string.sub(jk, 8))\n"                          \
    "      end\n"                                                                              \
    "    end\n"                                                                                \
    "  end\n"                                                                                  \
    "  if live then\n"                                                                         \
    "    local c = redis.call('HMGET', jk, 'finished', 'total', 'running', 'cancel', "         \
    "'halt')\n"                                                                                \
    "    local stopping = c[4] == '1' or c[5] == '1'\n"                                        \
    "    if tonumber(c[1]) >= tonumber(c[2]) or (stopping and tonumber(c[3]) <= 0) then\n"     \
    "      return {1, first}\n"                                                                \
    "    end\n"                                                                                \
    "  end\n"                                                                                  \
    "  redis.call('XACK', '" STREAM "', '" GROUP "', entry)\n"                                 \
    "  redis.call('XDEL', '" STREAM "', entry)\n"                                              \
    "  return {0, first}\n"                                                                    \
    "end\n"

/* KEYS: job, res. ARGV: case index, want body. */
static const char lua_pickup[] =
    LUA_FN_PICKUP "return pickup(KEYS[1], KEYS[2], ARGV[1], ARGV[2])\n";

/* KEYS: job, res. ARGV: case index, kind, payload, entry id, counters. */
static const char lua_store[] = LUA_FN_STORE
    "return store(KEYS[1], KEYS[2], ARGV[1], ARGV[2], ARGV[3], ARGV[4], ARGV[5])\n";

/* One round trip per case in a busy worker: stores the outcome of the previous case (when
 * ARGV has one) and delivers the next entry with its pickup. The job keys are named from
 * the ids inside the script (a standalone Redis, not Redis Cluster).
 * KEYS: stream. ARGV: consumer, cached job id[, job id, case index, kind, payload, entry,
 * counters].
 * Returns {complete, first[, entry id, job id, case index, pickup reply]}. */
static const char lua_step[] = LUA_FN_PICKUP LUA_FN_STORE
    "local res = {0, 0}\n"
    "if #ARGV > 2 then\n"
    "  res = store('ri:job:' .. ARGV[3], 'ri:res:' .. ARGV[3], ARGV[4], ARGV[5], ARGV[6], "
    "ARGV[7], ARGV[8])\n"
    "end\n"
    "local r = redis.call('XREADGROUP', 'GROUP', '" GROUP "', ARGV[1], 'COUNT', 1,\n"
    "  'STREAMS', KEYS[1], '>')\n"
    "if not r then return res end\n"
    "local en = r[1][2][1]\n"
    "local job, idx = '', ''\n"
    "for k = 1, #en[2], 2 do\n"
    "  if en[2][k] == 'job' then job = en[2][k + 1] end\n"
    "  if en[2][k] == 'case' then idx = en[2][k + 1] end\n"
    "end\n"
    "if job == '' or idx == '' then return {res[1], res[2], en[1], job, idx, {'bad'}} end\n"
    "local want = '1'\n"
    "if job == ARGV[2] then want = '0' end\n"
    "return {res[1], res[2], en[1], job, idx,\n"
    "  pickup('ri:job:' .. job, 'ri:res:' .. job, idx, want)}\n";

/* KEYS: job, res, stream, finished zset, bytes hash. ARGV: state, result, problem JSON,
 * entry id ('' for none), retain seconds, retain count, retain bytes, unlisted ttl, id,
 * retain min seconds (a job younger than that is not evicted by count or bytes), retain
 * count of inventories, this replica's name, the callback lease (s). A job with a callback
 * records when it ended ('ended') and its delivery is leased to this replica (ri:cbq, by
 * lease expiry; ri:cbowner, the holder). An inventory (kind 'inventory') is retained on its own
 * zset and bytes hash (ri:ifinished, ri:ifbytes: by count and age only), and a done one keeps
 * its body and its chunks' records (ri:res) for the tables, expiring with the job. Returns {ms,
 * callback, done, total, kind}: ms -1, or the ms from acceptance when this call made the job
 * final, with its callback member ('' none) and case counts. Evicts the oldest finished jobs
 * past the limits (their keys are named from the id: a standalone Redis, not Redis Cluster). */
static const char lua_finalize[] =
    "local s = redis.call('HMGET', KEYS[1], 'state', 'listed', 'kind')\n"
    "local made = -1\n"
    "local inv = s[3] == 'inventory'\n"
    "local zk, bk, rn, rb = KEYS[4], KEYS[5], ARGV[6], ARGV[7]\n"
    "if inv then zk, bk, rn, rb = 'ri:ifinished', 'ri:ifbytes', ARGV[11], '1e18' end\n"
    "local keep = inv and ARGV[1] == 'done'\n"
    "local cb = redis.call('HGET', KEYS[1], 'callback') or ''\n"
    "local done = redis.call('HGET', KEYS[1], 'done') or '0'\n"
    "local total = redis.call('HGET', KEYS[1], 'total') or '0'\n"
    "if s[1] == 'queued' or s[1] == 'running' then\n"
    "  local t = redis.call('TIME')\n"
    "  local now = tonumber(t[1])\n"
    "  local acc = tonumber(redis.call('HGET', KEYS[1], 'accepted') or '0')\n"
    "  made = math.max(0, now * 1000 + math.floor(tonumber(t[2]) / 1000) - acc)\n"
    "  redis.call('HSET', KEYS[1], 'state', ARGV[1], 'result', ARGV[2], 'problem', ARGV[3])\n"
    "  if not keep then\n"
    "    redis.call('HDEL', KEYS[1], 'body')\n"
    "    redis.call('DEL', KEYS[2])\n"
    "  end\n"
    "  if s[2] == '1' then\n"
    "    redis.call('EXPIRE', KEYS[1], ARGV[5])\n"
    "    if keep then redis.call('EXPIRE', KEYS[2], ARGV[5]) end\n"
    "    redis.call('ZADD', zk, now, ARGV[9])\n"
    "    redis.call('HSET', bk, ARGV[9], #ARGV[2])\n"
    "    local total = 0\n"
    "    for _, b in ipairs(redis.call('HVALS', bk)) do total = total + tonumber(b) end\n"
    "    while true do\n"
    "      local old = redis.call('ZRANGE', zk, 0, 0, 'WITHSCORES')\n"
    "      if #old == 0 then break end\n"
    "      local n = redis.call('ZCARD', zk)\n"
    "      local age = now - tonumber(old[2])\n"
    "      local over = n > tonumber(rn) or total > tonumber(rb)\n"
    "      if age <= tonumber(ARGV[5]) and not (over and age >= tonumber(ARGV[10])) then\n"
    "        break\n"
    "      end\n"
    "      local b = tonumber(redis.call('HGET', bk, old[1]) or '0')\n"
    "      total = total - b\n"
    "      redis.call('ZREM', zk, old[1])\n"
    "      redis.call('HDEL', bk, old[1])\n"
    "      redis.call('DEL', 'ri:job:' .. old[1], 'ri:res:' .. old[1])\n"
    "    end\n"
    "  else\n"
    "    redis.call('EXPIRE', KEYS[1], ARGV[8])\n"
    "  end\n"
    "  redis.call('PUBLISH', 'ri:final', ARGV[9])\n"
    "  if cb ~= '' then\n"
    "    local ts = tonumber(t[1]) + tonumber(t[2]) / 1e6\n"
    "    redis.call('HSET', KEYS[1], 'ended', tostring(ts))\n"
    "    redis.call('ZADD', 'ri:cbq', ts + tonumber(ARGV[13]), ARGV[9])\n"
    "    redis.call('HSET', 'ri:cbowner', ARGV[9], ARGV[12])\n"
    "  end\n"
    "end\n"
    "if ARGV[4] ~= '' then\n"
    "  redis.call('XACK', KEYS[3], '" GROUP "', ARGV[4])\n"
    "  redis.call('XDEL', KEYS[3], ARGV[4])\n"
    "end\n"
    "return {made, cb, done, total, s[3] or ''}\n";

/* KEYS: job. ARGV: the callback member, id, '1' when the delivery is over (delivered or
 * failed: its lease goes). Replaced only while the job exists. */
static const char lua_set_callback[] =
    "if redis.call('EXISTS', KEYS[1]) == 0 or ARGV[3] == '1' then\n"
    "  redis.call('ZREM', 'ri:cbq', ARGV[2])\n"
    "  redis.call('HDEL', 'ri:cbowner', ARGV[2])\n"
    "end\n"
    "if redis.call('EXISTS', KEYS[1]) == 0 then return 0 end\n"
    "redis.call('HSET', KEYS[1], 'callback', ARGV[1])\n"
    "return 1\n";

/* KEYS: ri:cbq, ri:cbowner. ARGV: this replica's name, lease (s). Takes over the callback
 * delivery whose lease ran out first (its holder died or stalled): the lease becomes this
 * replica's. Returns {} (none due), {id, ''} (its job is gone: dropped), or {id, member,
 * s since the job ended, state, kind, done, total, problem}. */
static const char lua_cb_take[] =
    "local t = redis.call('TIME')\n"
    "local now = tonumber(t[1]) + tonumber(t[2]) / 1e6\n"
    "local due = redis.call('ZRANGEBYSCORE', KEYS[1], '-inf', now, 'LIMIT', 0, 1)\n"
    "if #due == 0 then return {} end\n"
    "local id = due[1]\n"
    "local f = redis.call('HMGET', 'ri:job:' .. id, 'callback', 'ended', 'state', 'kind',\n"
    "  'done', 'total', 'problem')\n"
    "if not f[1] or f[1] == '' then\n"
    "  redis.call('ZREM', KEYS[1], id)\n"
    "  redis.call('HDEL', KEYS[2], id)\n"
    "  return {id, ''}\n"
    "end\n"
    "redis.call('ZADD', KEYS[1], now + tonumber(ARGV[2]), id)\n"
    "redis.call('HSET', KEYS[2], id, ARGV[1])\n"
    "return {id, f[1], tostring(now - tonumber(f[2] or now)), f[3] or '', f[4] or '',\n"
    "  f[5] or '0', f[6] or '0', f[7] or ''}\n";

/* KEYS: ri:cbq, ri:cbowner. ARGV: this replica's name, lease (s), ids: renews the leases of
 * the deliveries it holds (not one another replica took over). Returns the count. */
static const char lua_cb_renew[] =
    "local t = redis.call('TIME')\n"
    "local exp = tonumber(t[1]) + tonumber(t[2]) / 1e6 + tonumber(ARGV[2])\n"
    "local n = 0\n"
    "for i = 3, #ARGV do\n"
    "  if redis.call('HGET', KEYS[2], ARGV[i]) == ARGV[1] then\n"
    "    redis.call('ZADD', KEYS[1], 'XX', exp, ARGV[i])\n"
    "    n = n + 1\n"
    "  end\n"
    "end\n"
    "return n\n";

/* KEYS: job. ARGV: id. Returns the final state, 'gone', 'finalize' (nothing in flight:
 * the caller finalises it as cancelled now) or 'running'. */
static const char lua_cancel[] =
    "local s = redis.call('HMGET', KEYS[1], 'state', 'running')\n"
    "if not s[1] then return 'gone' end\n"
    "if s[1] ~= 'queued' and s[1] ~= 'running' then return s[1] end\n"
    "redis.call('HSET', KEYS[1], 'cancel', 1)\n"
    "redis.call('PUBLISH', 'ri:cancel', ARGV[1])\n"
    "if s[1] == 'queued' or tonumber(s[2]) <= 0 then return 'finalize' end\n"
    "return 'running'\n";

/* KEYS: job. ARGV: case index. Un-counts an attempt that is handed back at shutdown. */
static const char lua_handback[] =
    "if redis.call('EXISTS', KEYS[1]) == 0 then return 0 end\n"
    "local att = redis.call('HINCRBY', KEYS[1], 'att:' .. ARGV[1], -1)\n"
    "if att <= 0 then redis.call('HINCRBY', KEYS[1], 'running', -1) end\n"
    "return 1\n";

/* KEYS: stream. ARGV: group, idle ms. Removes the group's consumers that hold no pending
 * entry and have not read for longer than the idle time: those of replicas that died or
 * were stopped (a live worker reads at least every 0.5 s; one computing a case holds its
 * entry, so it is never removed). Atomic, so no read of a consumer can interleave.
 * Returns the number removed. */
static const char lua_reap[] =
    "local n = 0\n"
    "for _, c in ipairs(redis.call('XINFO', 'CONSUMERS', KEYS[1], ARGV[1])) do\n"
    "  local f = {}\n"
    "  for i = 1, #c, 2 do f[c[i]] = c[i + 1] end\n"
    "  if tonumber(f['pending']) == 0 and tonumber(f['idle']) > tonumber(ARGV[2]) then\n"
    "    redis.call('XGROUP', 'DELCONSUMER', KEYS[1], ARGV[1], f['name'])\n"
    "    n = n + 1\n"
    "  end\n"
    "end\n"
    "return n\n";

/* ---- connections ---------------------------------------------------------------------- */

typedef struct rconn {
    redisContext *c;
    double next_try, backoff;
} rconn;

/* What the engine needs from rid_engine_config, plus the parsed --queue URL. */
typedef struct rid_redis_config {
    char host[256];
    unsigned port, db;
    unsigned workers, retain_count, retain_seconds, max_deliveries, inventory_retain;
    size_t retain_bytes, max_stream_len;
    double job_deadline_s, claim_idle_s, claim_every_s, command_timeout_s, retain_min_s;
    double reap_idle_s;      /* a consumer silent this long with nothing pending is removed */
    double cb_lease_s;       /* a callback delivery not renewed this long is taken over */
    const char *inv_tmp_dir; /* --inventory-tmp-dir (borrowed; NULL: $TMPDIR or /tmp) */
    void (*on_final)(void *ctx, rid_job *j, const rid_job_view *v);
    void *on_final_ctx;
} rid_redis_config;

typedef struct rid_redis rid_redis;

/* A handle: the id and the case count; the job itself is in Redis. */
typedef struct rr_job {
    rid_job base;
    size_t total;
    int inventory; /* an inventory job (its cases are chunks of the inventory's cases) */
} rr_job;

#define N_DONE 2 /* done inventories held for their tables by one replica */

typedef struct worker {
    rid_redis *e;
    pthread_t thread;
    unsigned index;
    rconn conn;
    char consumer[96];
    ri_api_worker *wk;
    /* the case in hand; job_id is written under mu (the subscriber reads it) */
    char next_id[33], job_id[33];
    atomic_int cancel; /* set by the subscriber for job_id */
    char entry[64];
    size_t idx;
    double deadline, next_beat;
    /* the outcome of the last case, stored with the next round trip (lua_step) */
    struct {
        int has;
        char job_id[33], entry[64];
        size_t idx;
        int kind; /* case_kind */
        char *payload;
        size_t payload_len;
        char counters[96]; /* lua store's counters ("" none) */
    } out;
    /* the parsed request (or inventory, with this worker's cache of its case values) of
     * the last job seen */
    char cached_id[33];
    ri_request *cached_rq;
    ri_inventory *cached_inv;
    ri_inventory_cases *inv_cases;
    int cached_hook; /* RID_TEST_HOOKS: the cached job carries the crash (1) or hang (2) mark */
    double last_claim;
    char claim_cursor[64]; /* XAUTOCLAIM's scan position ("0-0" = from the start) */
    double untimed;        /* s of the current case not spent by the engine (compute, waits) */
} worker;

struct rid_redis {
    rid_engine base; /* first: a rid_engine * is a rid_redis * */
    rid_redis_config cfg;
    pthread_mutex_t mu; /* waiters, worker job ids, the HTTP pool */
    pthread_cond_t pool_cv, timer_cv, idle_cv;
    rconn http[N_HTTP_CONNS];
    int http_busy[N_HTTP_CONNS];
    rconn timer_conn, sub_conn;
    worker *workers;
    size_t n_workers;
    rid_waitlist wl;
    struct {
        const char *text;
        char sha[41];
    } shas[N_SCRIPTS]; /* the scripts' SHA1 (SCRIPT LOAD), under mu */
    size_t n_shas;
    size_t busy;
    pthread_t timer, sub;
    int timer_started, sub_started;
    atomic_int stop, draining, abort_cases, up, no_waits;
    atomic_ulong claims, redeliveries, poisoned, worker_redis_us, cases_handled, reaped;
    atomic_long rtt_us;
    atomic_size_t stream_len, pending;
    rid_inv_done *done[N_DONE]; /* under mu; done[0] the newest */
    atomic_ulong inv_builds, cb_taken;
    char name[96];    /* HOST-PID: the callback leases' holder */
    char (*held)[33]; /* under mu: ids of the callback deliveries this replica holds */
    size_t n_held, cap_held;
};

static double now_s(void)
{
    return rid_now();
}

static struct timeval tv_of(double s)
{
    struct timeval tv;
    tv.tv_sec = (time_t)s;
    tv.tv_usec = (suseconds_t)((s - (double)tv.tv_sec) * 1e6);
    return tv;
}

static void sleep_s(double s)
{
    struct timespec ts = {(time_t)s, (long)((s - (double)(time_t)s) * 1e9)};
    nanosleep(&ts, NULL);
}

static void rconn_drop(rconn *rc)
{
    if (rc->c) {
        redisFree(rc->c);
        rc->c = NULL;
    }
    rc->backoff = rc->backoff <= 0 ? 0.1 : (rc->backoff * 2 > 2.0 ? 2.0 : rc->backoff * 2);
    rc->next_try = now_s() + rc->backoff;
}

/* The context of rc, connecting when due; NULL while Redis is unreachable. */
static redisContext *rconn_get(rid_redis *e, rconn *rc)
{
    if (rc->c) {
        return rc->c;
    }
    if (now_s() < rc->next_try) {
        return NULL;
    }
    redisContext *c = redisConnectWithTimeout(e->cfg.host, (int)e->cfg.port, tv_of(1.0));
    if (!c || c->err) {
        if (c) {
            redisFree(c);
        }
        rconn_drop(rc);
        atomic_store(&e->up, 0);
        return NULL;
    }
    redisSetTimeout(c, tv_of(e->cfg.command_timeout_s));
    redisEnableKeepAlive(c);
    if (e->cfg.db) {
        redisReply *r = redisCommand(c, "SELECT %u", e->cfg.db);
        int bad = !r || r->type == REDIS_REPLY_ERROR;
        freeReplyObject(r);
        if (bad) {
            redisFree(c);
            rconn_drop(rc);
            return NULL;
        }
    }
    rc->c = c;
    rc->backoff = 0;
    return c;
}

/* Runs one command on rc. NULL when Redis is unreachable (the context is dropped); an
 * error reply is returned as such. A context that had been idle may have been closed by a
 * Redis restart: then the command is sent once more on a fresh connection (every script
 * here is idempotent for that: a repeated submit or store changes nothing). */
static redisReply *rcmd(rid_redis *e, rconn *rc, int argc, const char **argv,
                        const size_t *lens)
{
    for (int attempt = 0; attempt < 2; attempt++) {
        int reused = rc->c != NULL;
        redisContext *c = rconn_get(e, rc);
        if (!c) {
            return NULL;
        }
        redisReply *r = redisCommandArgv(c, argc, argv, lens);
        if (r) {
            return r;
        }
        redisFree(c);
        rc->c = NULL;
        if (!reused) {
            break;
        }
        rc->next_try = 0; /* reconnect at once, once */
    }
    rconn_drop(rc);
    atomic_store(&e->up, 0);
    return NULL;
}

/* The SHA1 of script as Redis knows it (SCRIPT LOAD once per script, kept in e->shas);
 * into sha[41], 0 on success. */
static int script_sha(rid_redis *e, rconn *rc, const char *script, char sha[41])
{
    int found = 0;
    pthread_mutex_lock(&e->mu);
    for (size_t i = 0; i < e->n_shas && !found; i++) {
        if (e->shas[i].text == script) {
            memcpy(sha, e->shas[i].sha, 41);
            found = 1;
        }
    }
    pthread_mutex_unlock(&e->mu);
    if (found) {
        return 0;
    }
    const char *argv[] = {"SCRIPT", "LOAD", script};
    redisReply *r = rcmd(e, rc, 3, argv, NULL);
    int ok = r && r->type == REDIS_REPLY_STRING && r->len == 40;
    if (ok) {
        memcpy(sha, r->str, 41);
        pthread_mutex_lock(&e->mu);
        if (e->n_shas < N_SCRIPTS) {
            e->shas[e->n_shas].text = script;
            memcpy(e->shas[e->n_shas++].sha, sha, 41);
        }
        pthread_mutex_unlock(&e->mu);
    }
    freeReplyObject(r);
    return ok ? 0 : -1;
}

/* EVALSHA (EVAL when Redis lost the script, e.g. after a restart) of a script with nk
 * keys then na arguments; alens may be NULL (all strings). */
static redisReply *reval(rid_redis *e, rconn *rc, const char *script, int nk, const char **keys,
                         int na, const char **args, const size_t *alens)
{
    const char *argv[32];
    size_t lens[32];
    char nks[8], sha[41];
    int k = 0;
    snprintf(nks, sizeof nks, "%d", nk);
    int have = script_sha(e, rc, script, sha) == 0;
    argv[k] = have ? "EVALSHA" : "EVAL";
    lens[k] = strlen(argv[k]);
    k++;
    argv[k] = have ? sha : script;
    lens[k++] = strlen(argv[1]);
    argv[k] = nks;
    lens[k++] = strlen(nks);
    for (int i = 0; i < nk; i++, k++) {
        argv[k] = keys[i];
        lens[k] = strlen(keys[i]);
    }
    for (int i = 0; i < na; i++, k++) {
        argv[k] = args[i];
        lens[k] = alens ? alens[i] : strlen(args[i]);
    }
    redisReply *r = rcmd(e, rc, k, argv, lens);
    if (have && r && r->type == REDIS_REPLY_ERROR && r->str &&
        strncmp(r->str, "NOSCRIPT", 8) == 0) {
        freeReplyObject(r);
        argv[0] = "EVAL";
        lens[0] = 4;
        argv[1] = script;
        lens[1] = strlen(script);
        r = rcmd(e, rc, k, argv, lens);
    }
    return r;
}

static int reply_ok(const redisReply *r)
{
    return r && r->type != REDIS_REPLY_ERROR;
}

/* ---- the HTTP-side pool ------------------------------------------------------------- */

static rconn *pool_take(rid_redis *e)
{
    pthread_mutex_lock(&e->mu);
    for (;;) {
        for (size_t i = 0; i < N_HTTP_CONNS; i++) {
            if (!e->http_busy[i]) {
                e->http_busy[i] = 1;
                pthread_mutex_unlock(&e->mu);
                return &e->http[i];
            }
        }
        pthread_cond_wait(&e->pool_cv, &e->mu);
    }
}

static void pool_give(rid_redis *e, rconn *rc)
{
    pthread_mutex_lock(&e->mu);
    e->http_busy[rc - e->http] = 0;
    pthread_cond_signal(&e->pool_cv);
    pthread_mutex_unlock(&e->mu);
}

/* ---- small helpers ------------------------------------------------------------------ */

static void key_of(char *out, size_t n, const char *kind, const char *id)
{
    snprintf(out, n, "ri:%s:%s", kind, id);
}

/* ri_api_problem <-> a compact JSON record (malloc'd string / parsed in place). */
static char *problem_encode(const ri_api_problem *pb)
{
    json_t *o = json_pack("{s:i,s:s,s:s,s:s,s:i,s:i}", "status", pb->status, "title", pb->title,
                          "detail", pb->detail, "pointer", pb->pointer, "line", pb->line,
                          "column", pb->column);
    char *s = o ? json_dumps(o, JSON_COMPACT) : NULL;
    json_decref(o);
    return s;
}

static void problem_decode(const char *s, size_t len, ri_api_problem *pb)
{
    json_t *o = json_loadb(s, len, 0, NULL);
    const char *title = "", *detail = "", *pointer = "";
    memset(pb, 0, sizeof *pb);
    if (!o || json_unpack(o, "{s:i,s:s,s:s,s:s,s:i,s:i}", "status", &pb->status, "title",
                          &title, "detail", &detail, "pointer", &pointer, "line", &pb->line,
                          "column", &pb->column) != 0) {
        rid_problem_set(pb, 500, "Internal error", "the stored failure could not be read");
    } else {
        snprintf(pb->title, sizeof pb->title, "%s", title);
        snprintf(pb->detail, sizeof pb->detail, "%s", detail);
        snprintf(pb->pointer, sizeof pb->pointer, "%s", pointer);
    }
    json_decref(o);
}

static const rid_engine_type redis_type;

static rid_redis *E(rid_engine *e)
{
    return (rid_redis *)e;
}

/* A handle for job id (NULL: a fresh id), or NULL when out of memory. */
static rid_job *handle_new(rid_redis *e, const char *id, size_t total)
{
    rr_job *j = calloc(1, sizeof *j);
    if (!j || rid_job_base_init(&j->base, &e->base) != 0) {
        free(j);
        return NULL;
    }
    if (id) {
        snprintf(j->base.id, sizeof j->base.id, "%s", id);
    }
    j->total = total;
    return &j->base;
}

static void rr_job_free(rid_job *j)
{
    free((rr_job *)j);
}

/* ---- submit, find, view, cancel ------------------------------------------------------ */

/* Runs lua_submit for the new job j with its args (the first 6 as lua_submit documents,
 * then field pairs; lens of each): j becomes *out on RID_SUBMIT_OK, else is dropped. */
static rid_submit submit_script(rid_redis *e, rid_job *j, const char **args, size_t *lens,
                                int na, rid_job **out)
{
    char key[64], cap[24];
    key_of(key, sizeof key, "job", j->id);
    snprintf(cap, sizeof cap, "%zu", e->cfg.max_stream_len);
    args[0] = j->id;
    lens[0] = strlen(j->id);
    args[4] = cap;
    lens[4] = strlen(cap);
    const char *keys[] = {key, STREAM};
    rconn *rc = pool_take(e);
    redisReply *r = reval(e, rc, lua_submit, 2, keys, na, args, lens);
    pool_give(e, rc);
    if (!reply_ok(r)) {
        if (r) {
            fprintf(stderr, "railimpactd: redis submit: %s\n", r->str);
        }
        freeReplyObject(r);
        rid_job_unref(&j);
        return RID_SUBMIT_UNAVAILABLE;
    }
    int accepted = r->type == REDIS_REPLY_INTEGER && r->integer == 1;
    freeReplyObject(r);
    if (!accepted) {
        rid_job_unref(&j);
        rid_metrics_reject(RID_REJ_QUEUE_FULL);
        return RID_SUBMIT_FULL;
    }
    *out = j;
    return RID_SUBMIT_OK;
}

static rid_submit rr_submit(rid_engine *base, ri_request *rq, const char *body, size_t len,
                            int listed, const char *callback, rid_job **out)
{
    rid_redis *e = E(base);
    *out = NULL;
    size_t total = ri_request_case_count(rq);
    ri_request_free(&rq);
    if (atomic_load(&e->draining)) {
        rid_metrics_reject(RID_REJ_DRAINING);
        return RID_SUBMIT_DRAINING;
    }
    char tot[24];
    rid_job *j = total ? handle_new(e, NULL, total) : NULL;
    if (!j) {
        return RID_SUBMIT_NOMEM;
    }
    snprintf(tot, sizeof tot, "%zu", total);
    const char *cb = callback ? callback : "";
    const char *args[] = {"", body, tot, listed ? "1" : "0", "", cb};
    size_t lens[] = {0, len, strlen(tot), 1, 0, strlen(cb)};
    return submit_script(e, j, args, lens, 6, out);
}

static const char *const field_names[] = {"state",  "done",   "total",    "cancel", "problem",
                                          "result", "listed", "callback", "kind"};
enum {
    F_STATE,
    F_DONE,
    F_TOTAL,
    F_CANCEL,
    F_PROBLEM,
    F_RESULT,
    F_LISTED,
    F_CALLBACK,
    F_KIND,
    F_COUNT
};

/* HMGET of the job's fields (all, or all but the result); NULL if unreachable. */
static redisReply *job_fields(rid_redis *e, const char *id, int with_result)
{
    char key[64];
    key_of(key, sizeof key, "job", id);
    const char *argv[2 + F_COUNT] = {"HMGET", key};
    for (int i = 0; i < F_COUNT; i++) {
        argv[2 + i] = (i == F_RESULT && !with_result) ? "-" : field_names[i];
    }
    rconn *rc = pool_take(e);
    redisReply *r = rcmd(e, rc, 2 + F_COUNT, argv, NULL);
    pool_give(e, rc);
    if (r && (r->type != REDIS_REPLY_ARRAY || r->elements != F_COUNT)) {
        freeReplyObject(r);
        r = NULL;
    }
    return r;
}

static const char *fstr(const redisReply *r, int f)
{
    const redisReply *x = r->element[f];
    return x->type == REDIS_REPLY_STRING ? x->str : NULL;
}

static rid_job_state state_of(const char *s)
{
    static const char *const names[] = {"queued", "running", "done", "failed", "cancelled"};
    for (int i = 0; s && i < 5; i++) {
        if (strcmp(s, names[i]) == 0) {
            return (rid_job_state)i;
        }
    }
    return RID_JOB_QUEUED;
}

/* A listed job by id whose kind is an inventory (inventory 1) or a prediction (0). */
static rid_job *find_kind(rid_redis *e, const char *id, int inventory)
{
    if (strlen(id) != 32 || strspn(id, "0123456789abcdef") != 32) {
        return NULL;
    }
    redisReply *r = job_fields(e, id, 0);
    rid_job *j = NULL;
    const char *listed = r ? fstr(r, F_LISTED) : NULL;
    const char *kind = r ? fstr(r, F_KIND) : NULL;
    if (listed && fstr(r, F_STATE) && strcmp(listed, "1") == 0 &&
        (kind && strcmp(kind, "inventory") == 0) == inventory) {
        j = handle_new(e, id, strtoull(fstr(r, F_TOTAL) ? fstr(r, F_TOTAL) : "0", NULL, 10));
    }
    if (j) {
        ((rr_job *)j)->inventory = inventory;
    }
    freeReplyObject(r);
    return j;
}

static rid_job *rr_find(rid_engine *base, const char *id)
{
    return find_kind(E(base), id, 0);
}

/* A result blob's storage: one part inside a Redis reply. */
typedef struct reply_part {
    rid_bytes part;
    redisReply *r;
} reply_part;

static void release_part(void *p)
{
    reply_part *rp = p;
    freeReplyObject(rp->r);
    free(rp);
}

static void rr_view(rid_engine *base, rid_job *j, rid_job_view *v)
{
    rid_redis *e = E(base);
    memset(v, 0, sizeof *v);
    v->total = ((rr_job *)j)->total;
    redisReply *r = job_fields(e, j->id, 1);
    if (!r || !fstr(r, F_STATE)) {
        freeReplyObject(r); /* unreachable, or expired since it was found */
        v->unavailable = 1;
        return;
    }
    v->state = state_of(fstr(r, F_STATE));
    v->done = strtoull(fstr(r, F_DONE) ? fstr(r, F_DONE) : "0", NULL, 10);
    v->cancel_requested = fstr(r, F_CANCEL) && strcmp(fstr(r, F_CANCEL), "1") == 0;
    const redisReply *res = r->element[F_RESULT], *pb = r->element[F_PROBLEM];
    const char *cb = fstr(r, F_CALLBACK);
    v->callback = cb && cb[0] ? strdup(cb) : NULL;
    if ((v->state == RID_JOB_FAILED || v->state == RID_JOB_CANCELLED) &&
        pb->type == REDIS_REPLY_STRING) {
        problem_decode(pb->str, pb->len, &v->problem);
    }
    if (v->state == RID_JOB_DONE && res->type == REDIS_REPLY_STRING) {
        reply_part *rp = malloc(sizeof *rp);
        if (rp) { /* the blob keeps the reply: no copy of the result */
            rp->part.data = res->str;
            rp->part.len = res->len;
            rp->r = r;
            v->result = rid_blob_parts(&rp->part, 1, release_part, rp);
            return;
        }
    }
    freeReplyObject(r);
}

/* ---- inventories: views and the replica's done results ------------------------------- */

/* Cases per chunk (one stream entry): about 64 chunks an inventory, 1 to 256 cases each —
 * enough entries to spread one inventory over every replica's workers and to lose at most
 * one chunk's work per dead worker, few enough that the per-entry Redis cost (about three
 * round trips) stays negligible next to a case's computation. */
static size_t chunk_cases(size_t cases)
{
    size_t c = (cases + 63) / 64;
    return c < 1 ? 1 : (c > 256 ? 256 : c);
}

static const char *const inv_fields[] = {"state",    "cdone",  "cases",    "hits",
                                         "computed", "joints", "sections", "cancel",
                                         "problem",  "result", "callback"};
enum {
    I_STATE,
    I_CDONE,
    I_CASES,
    I_HITS,
    I_COMPUTED,
    I_JOINTS,
    I_SECTIONS,
    I_CANCEL,
    I_PROBLEM,
    I_SUMMARY,
    I_CALLBACK,
    I_COUNT
};

static size_t count_of(const redisReply *r)
{
    return r->type == REDIS_REPLY_STRING ? strtoull(r->str, NULL, 10) : 0;
}

/* Inventory id's view, read on rc. */
static void inv_view_on(rid_redis *e, rconn *rc, const char *id, rid_inv_view *v)
{
    char jk[64];
    key_of(jk, sizeof jk, "job", id);
    const char *argv[2 + I_COUNT] = {"HMGET", jk};
    memcpy((void *)(argv + 2), (const void *)inv_fields, sizeof inv_fields);
    redisReply *r = rcmd(e, rc, 2 + I_COUNT, argv, NULL);
    memset(v, 0, sizeof *v);
    if (!r || r->type != REDIS_REPLY_ARRAY || r->elements != I_COUNT || !fstr(r, I_STATE)) {
        freeReplyObject(r); /* unreachable, or expired since it was found */
        v->unavailable = 1;
        return;
    }
    v->state = state_of(fstr(r, I_STATE));
    v->prog.cases_done = count_of(r->element[I_CDONE]);
    v->prog.cases_total = count_of(r->element[I_CASES]);
    v->prog.cache_hits = count_of(r->element[I_HITS]);
    v->prog.cases_computed = count_of(r->element[I_COMPUTED]);
    v->joints = count_of(r->element[I_JOINTS]);
    v->sections = count_of(r->element[I_SECTIONS]);
    v->cancel_requested = fstr(r, I_CANCEL) && strcmp(fstr(r, I_CANCEL), "1") == 0;
    const redisReply *pb = r->element[I_PROBLEM];
    if ((v->state == RID_JOB_FAILED || v->state == RID_JOB_CANCELLED) &&
        pb->type == REDIS_REPLY_STRING) {
        problem_decode(pb->str, pb->len, &v->problem);
    }
    const char *sum = fstr(r, I_SUMMARY), *cb = fstr(r, I_CALLBACK);
    v->summary = v->state == RID_JOB_DONE && sum && sum[0] ? strdup(sum) : NULL;
    v->callback = cb && cb[0] ? strdup(cb) : NULL;
    freeReplyObject(r);
}

/* The done inventory id held by this replica (a new reference), or NULL. */
static rid_inv_done *done_find(rid_redis *e, const char *id)
{
    rid_inv_done *d = NULL;
    pthread_mutex_lock(&e->mu);
    for (size_t i = 0; i < N_DONE && !d; i++) {
        if (e->done[i] && strcmp(e->done[i]->id, id) == 0) {
            d = rid_inv_done_ref(e->done[i]);
        }
    }
    pthread_mutex_unlock(&e->mu);
    return d;
}

/* Holds d (the caller's reference) as the newest, dropping the oldest; when the same
 * inventory is held already (two builds raced), that one stays and d goes. Returns a new
 * reference to the one held. */
static rid_inv_done *done_put(rid_redis *e, rid_inv_done *d)
{
    rid_inv_done *drop = NULL, *held = NULL;
    pthread_mutex_lock(&e->mu);
    for (size_t i = 0; i < N_DONE && !held; i++) {
        if (e->done[i] && strcmp(e->done[i]->id, d->id) == 0) {
            held = rid_inv_done_ref(e->done[i]);
        }
    }
    if (!held) {
        drop = e->done[N_DONE - 1];
        for (size_t i = N_DONE - 1; i > 0; i--) {
            e->done[i] = e->done[i - 1];
        }
        e->done[0] = d;
        held = rid_inv_done_ref(d);
        d = NULL;
    }
    pthread_mutex_unlock(&e->mu);
    rid_inv_done_unref(&drop);
    rid_inv_done_unref(&d);
    return held;
}

/* Reads an inventory's chunk records in order (ri_inventory_records_fn): one HGET of
 * ri:res:{id} per chunk, each reply kept until the next call. */
typedef struct rec_reader {
    rid_redis *e;
    rconn *rc;
    char rk[64];
    size_t i, n;
    redisReply *r;
} rec_reader;

static int next_records(void *ctx, const void **recs, size_t *n)
{
    rec_reader *rr = ctx;
    freeReplyObject(rr->r);
    rr->r = NULL;
    *n = 0;
    if (rr->i >= rr->n) {
        return 0;
    }
    char idx[24];
    snprintf(idx, sizeof idx, "%zu", rr->i++);
    const char *argv[] = {"HGET", rr->rk, idx};
    rr->r = rcmd(rr->e, rr->rc, 3, argv, NULL);
    const size_t size = ri_inventory_record_size();
    if (!rr->r || rr->r->type != REDIS_REPLY_STRING || rr->r->len == 0 ||
        rr->r->len % size != 0) {
        return -1;
    }
    *recs = rr->r->str;
    *n = rr->r->len / size;
    return 0;
}

/* The result of done (or completing) inventory id from its stored chunks, read on rc: inv
 * is its network (stolen; NULL: parsed from the stored body). elapsed_s goes to its
 * summary. NULL with *pb (503: Redis could not be read). */
static rid_inv_done *build_done(rid_redis *e, rconn *rc, const char *id, ri_inventory *inv,
                                double elapsed_s, ri_api_problem *pb)
{
    char jk[64];
    key_of(jk, sizeof jk, "job", id);
    const char *argv[] = {"HMGET", jk, "total", "hits", "computed", "name", "body"};
    redisReply *f = rcmd(e, rc, inv ? 6 : 7, argv, NULL);
    rid_inv_done *d = NULL;
    if (!f || f->type != REDIS_REPLY_ARRAY || f->elements < 4 || !fstr(f, 0) || !fstr(f, 3) ||
        (!inv && !fstr(f, 4))) {
        rid_problem_set(pb, 503, "Service Unavailable",
                        "the inventory's stored results could not be read");
    } else if (inv || ri_inventory_parse(f->element[4]->str, f->element[4]->len, fstr(f, 3),
                                         &inv, pb) == 0) {
        rec_reader rr = {.e = e, .rc = rc, .n = count_of(f->element[0])};
        key_of(rr.rk, sizeof rr.rk, "res", id);
        ri_inventory_result *res = NULL;
        if (ri_inventory_result_from_records(inv, e->cfg.inv_tmp_dir, next_records, &rr,
                                             count_of(f->element[1]), count_of(f->element[2]),
                                             elapsed_s, &res, pb) == 0) {
            d = rid_inv_done_new(id, inv, res);
            inv = NULL;
            atomic_fetch_add(&e->inv_builds, 1);
        }
        freeReplyObject(rr.r);
    }
    ri_inventory_free(&inv);
    freeReplyObject(f);
    return d;
}

/* The callback deliveries this replica holds (their leases are renewed by the timer). */
static void held_add(rid_redis *e, const char *id)
{
    pthread_mutex_lock(&e->mu);
    if (e->n_held == e->cap_held) {
        size_t cap = e->cap_held ? 2 * e->cap_held : 16;
        void *p = realloc((void *)e->held, cap * sizeof *e->held);
        if (p) {
            e->held = p;
            e->cap_held = cap;
        }
    }
    if (e->n_held < e->cap_held) {
        snprintf(e->held[e->n_held++], sizeof e->held[0], "%s", id);
    }
    pthread_mutex_unlock(&e->mu);
}

static void held_remove(rid_redis *e, const char *id)
{
    pthread_mutex_lock(&e->mu);
    for (size_t i = 0; i < e->n_held; i++) {
        if (strcmp(e->held[i], id) == 0) {
            memcpy(e->held[i], e->held[--e->n_held], sizeof e->held[0]);
            break;
        }
    }
    pthread_mutex_unlock(&e->mu);
}

/* Hands job id's callback delivery to this replica's on_final: its state st, problem pb,
 * member cb (as stored), case counts, kind (an inventory's status document is read on rc
 * and rendered here), and when it ended (0: now). The delivery is then held here. */
static void hand_over(rid_redis *e, rconn *rc, const char *id, rid_job_state st,
                      const ri_api_problem *pb, const char *cb, size_t done, size_t total,
                      const char *kind, double ended_ago_s)
{
    if (!e->cfg.on_final || !cb || !cb[0]) {
        return;
    }
    rid_job_view v;
    memset(&v, 0, sizeof v);
    v.state = st;
    v.done = done;
    v.total = total;
    v.ended_ago_s = ended_ago_s;
    if (pb) {
        v.problem = *pb;
    }
    v.callback = strdup(cb);
    if (kind && strcmp(kind, "inventory") == 0) {
        rid_inv_view iv;
        rid_strbuf b = {0};
        inv_view_on(e, rc, id, &iv);
        rid_inv_status_render(id, &iv, 0, &b);
        rid_inv_view_release(&iv);
        v.doc = sb_take(&b, NULL);
    }
    rid_job *j = v.callback ? handle_new(e, id, v.total) : NULL;
    if (j) {
        held_add(e, id);
        e->cfg.on_final(e->cfg.on_final_ctx, j, &v);
    }
    rid_job_view_release(&v);
    rid_job_unref(&j);
}

/* A job this replica just made final (f: its callback member, cases done and total and
 * kind, from the finalise script). */
static void announce(rid_redis *e, rconn *rc, const char *id, rid_job_state st,
                     const ri_api_problem *pb, redisReply *const *f)
{
    hand_over(e, rc, id, st, pb, f[0]->type == REDIS_REPLY_STRING ? f[0]->str : NULL,
              count_of(f[1]), count_of(f[2]),
              f[3]->type == REDIS_REPLY_STRING ? f[3]->str : NULL, 0);
}

static void rr_set_callback(rid_engine *base, rid_job *j, const char *json, size_t len)
{
    rid_redis *e = E(base);
    char jk[64];
    key_of(jk, sizeof jk, "job", j->id);
    const int over =
        strstr(json, "\"state\":\"delivered\"") || strstr(json, "\"state\":\"failed\"");
    const char *keys[] = {jk};
    const char *args[] = {json, j->id, over ? "1" : "0"};
    const size_t lens[] = {len, strlen(j->id), 1};
    rconn *rc = pool_take(e);
    freeReplyObject(reval(e, rc, lua_set_callback, 1, keys, 3, args, lens));
    pool_give(e, rc);
    if (over) {
        held_remove(e, j->id);
    }
}

/* Finalises job id in state st with problem pb (failed/cancelled) or result (done); acks
 * entry when not "". rc is the caller's connection. 0 when stored, -1 if unreachable. */
static int finalize(rid_redis *e, rconn *rc, const char *id, rid_job_state st,
                    const char *result, size_t result_len, const ri_api_problem *pb,
                    const char *entry)
{
    char jk[64], rk[64], rs[24], rn[24], rb[24], ttl[24], rmin[32], ri[24], lease[32];
    key_of(jk, sizeof jk, "job", id);
    key_of(rk, sizeof rk, "res", id);
    snprintf(rs, sizeof rs, "%u", e->cfg.retain_seconds);
    snprintf(rn, sizeof rn, "%u", e->cfg.retain_count);
    snprintf(rb, sizeof rb, "%zu", e->cfg.retain_bytes);
    snprintf(ttl, sizeof ttl, "%d", UNLISTED_TTL_S);
    snprintf(rmin, sizeof rmin, "%.3f", e->cfg.retain_min_s);
    snprintf(ri, sizeof ri, "%u", e->cfg.inventory_retain);
    snprintf(lease, sizeof lease, "%.3f", e->cfg.cb_lease_s);
    char *pj = pb ? problem_encode(pb) : NULL;
    const char *keys[] = {jk, rk, STREAM, "ri:finished", "ri:fbytes"};
    const char *args[] = {rid_job_state_name(st),
                          result ? result : "",
                          pj ? pj : "",
                          entry,
                          rs,
                          rn,
                          rb,
                          ttl,
                          id,
                          rmin,
                          ri,
                          e->name,
                          lease};
    size_t lens[13];
    for (int i = 0; i < 13; i++) {
        lens[i] = i == 1 ? (result ? result_len : 0) : strlen(args[i]);
    }
    redisReply *r = reval(e, rc, lua_finalize, 5, keys, 13, args, lens);
    free(pj);
    int is4 = r && r->type == REDIS_REPLY_ARRAY && r->elements == 5;
    long long ms =
        is4 && r->element[0]->type == REDIS_REPLY_INTEGER ? r->element[0]->integer : -1;
    int ok = reply_ok(r);
    if (ms >= 0) {
        announce(e, rc, id, st, pb, r->element + 1);
    }
    freeReplyObject(r);
    if (ms >= 0) {
        rid_metrics_job(st == RID_JOB_DONE
                            ? RID_OUT_DONE
                            : (st == RID_JOB_FAILED ? RID_OUT_FAILED : RID_OUT_CANCELLED),
                        (double)ms * 1e-3);
    }
    return ok ? 0 : -1;
}

static void cancel_problem(ri_api_problem *pb, int inventory)
{
    rid_problem_set(pb, 409, "Cancelled",
                    inventory ? "the inventory was cancelled by DELETE"
                              : "the job was cancelled by DELETE");
}

static rid_job_state rr_cancel(rid_engine *base, rid_job *j)
{
    rid_redis *e = E(base);
    char jk[64];
    key_of(jk, sizeof jk, "job", j->id);
    const char *keys[] = {jk};
    const char *args[] = {j->id};
    rconn *rc = pool_take(e);
    redisReply *r = reval(e, rc, lua_cancel, 1, keys, 1, args, NULL);
    rid_job_state st = RID_JOB_RUNNING;
    if (r && r->type == REDIS_REPLY_STRING) {
        if (strcmp(r->str, "finalize") == 0) {
            ri_api_problem pb;
            cancel_problem(&pb, ((rr_job *)j)->inventory);
            finalize(e, rc, j->id, RID_JOB_CANCELLED, NULL, 0, &pb, "");
            st = RID_JOB_CANCELLED;
        } else if (strcmp(r->str, "running") != 0 && strcmp(r->str, "gone") != 0) {
            st = state_of(r->str);
        }
    }
    freeReplyObject(r);
    pool_give(e, rc);
    return st;
}

/* ---- inventories: submit, find, view, result ------------------------------------------ */

/* An inventory is one job whose "cases" are chunks of its cases (chunk_cases): its body is
 * the inventory's JSON form, and its hash adds kind, chunk, cases, joints, sections and the
 * counters cdone, hits and computed that every chunk's first store adds to. */
static rid_submit rr_inv_submit(rid_engine *base, const ri_inventory *inv, const char *callback,
                                rid_job **out)
{
    rid_redis *e = E(base);
    *out = NULL;
    if (atomic_load(&e->draining)) {
        rid_metrics_reject(RID_REJ_DRAINING);
        return RID_SUBMIT_DRAINING;
    }
    const size_t cases = ri_inventory_case_count(inv), per = chunk_cases(cases);
    const size_t chunks = (cases + per - 1) / per;
    size_t len = 0;
    char *body = ri_inventory_dump(inv, &len);
    rid_job *j = body && chunks ? handle_new(e, NULL, chunks) : NULL;
    if (!j) {
        free(body);
        return RID_SUBMIT_NOMEM;
    }
    ((rr_job *)j)->inventory = 1;
    char num[5][24];
    snprintf(num[0], sizeof num[0], "%zu", chunks);
    snprintf(num[1], sizeof num[1], "%zu", per);
    snprintf(num[2], sizeof num[2], "%zu", cases);
    snprintf(num[3], sizeof num[3], "%zu", ri_inventory_joint_count(inv));
    snprintf(num[4], sizeof num[4], "%zu", ri_inventory_section_count(inv));
    const char *cb = callback ? callback : "";
    const char *args[] = {
        "",       body,        num[0],     "1",    "",      cb,
        "kind",   "inventory", "chunk",    num[1], "cases", num[2],
        "joints", num[3],      "sections", num[4], "cdone", "0",
        "hits",   "0",         "computed", "0",    "name",  ri_inventory_name(inv)};
    size_t lens[24];
    for (int i = 0; i < 24; i++) {
        lens[i] = i == 1 ? len : strlen(args[i]);
    }
    rid_submit rc = submit_script(e, j, args, lens, 24, out);
    free(body);
    return rc;
}

static rid_job *rr_inv_find(rid_engine *base, const char *id)
{
    return find_kind(E(base), id, 1);
}

static void rr_inv_view(rid_engine *base, rid_job *j, rid_inv_view *v)
{
    rid_redis *e = E(base);
    rconn *rc = pool_take(e);
    inv_view_on(e, rc, j->id, v);
    pool_give(e, rc);
}

/* A done inventory's network and result: held by this replica (it completed it or built
 * it for an earlier table), else built from Redis now and held. */
static rid_inv_done *rr_inv_result(rid_engine *base, rid_job *j, ri_api_problem *pb)
{
    rid_redis *e = E(base);
    rid_inv_done *d = done_find(e, j->id);
    if (d) {
        return d;
    }
    rid_inv_view v;
    rr_inv_view(base, j, &v);
    rid_inv_view_release(&v);
    if (v.unavailable) {
        rid_problem_set(pb, 503, "Service Unavailable", "the job store cannot be reached");
        return NULL;
    }
    if (v.state != RID_JOB_DONE) {
        char detail[160];
        snprintf(detail, sizeof detail,
                 "the inventory is %s: its results exist only when it is done",
                 rid_job_state_name(v.state));
        rid_problem_set(pb, 409, "Conflict", detail);
        return NULL;
    }
    rconn *rc = pool_take(e);
    d = build_done(e, rc, j->id, NULL, 0, pb);
    pool_give(e, rc);
    return d ? done_put(e, d) : NULL;
}

/* ---- waiters ----------------------------------------------------------------------- */

/* 1 when the job is final or gone, 0 when not, -1 when Redis is unreachable. */
static int job_is_final(rid_redis *e, const char *id)
{
    redisReply *r = job_fields(e, id, 0);
    int fin = !r ? -1 : (!fstr(r, F_STATE) || rid_job_state_final(state_of(fstr(r, F_STATE))));
    freeReplyObject(r);
    return fin;
}

static int rr_wait(rid_engine *base, rid_waiter *w, rid_job *j, double timeout_s,
                   rid_wake_fn fn, void *ctx)
{
    rid_redis *e = E(base);
    pthread_mutex_lock(&e->mu);
    if (atomic_load(&e->no_waits)) {
        pthread_mutex_unlock(&e->mu);
        return 1;
    }
    rid_waitlist_add(&e->wl, w, j, timeout_s, fn, ctx);
    pthread_cond_signal(&e->timer_cv);
    pthread_mutex_unlock(&e->mu);
    /* Registered first, then checked: a final message cannot fall between the two. From
     * here on w and j belong to the waker: once fn ran, the request (which holds both) may
     * be gone, so the check uses a copy of the id, and w is only touched if it is still
     * in the list. */
    char id[sizeof j->id];
    memcpy(id, j->id, sizeof id);
    if (job_is_final(e, id) != 1) {
        return 0; /* unreachable: the deadline or a later final message wakes it */
    }
    pthread_mutex_lock(&e->mu);
    const rid_waiter *p = e->wl.head;
    while (p && p != w) {
        p = p->next;
    }
    int mine = p && rid_waitlist_remove(&e->wl, w);
    pthread_mutex_unlock(&e->mu);
    return mine ? 1 : 0; /* not mine: the subscriber already called fn */
}

static int rr_unwait(rid_engine *base, rid_waiter *w)
{
    rid_redis *e = E(base);
    pthread_mutex_lock(&e->mu);
    int was = rid_waitlist_remove(&e->wl, w);
    pthread_mutex_unlock(&e->mu);
    return was;
}

static void rr_release_waiters(rid_engine *base)
{
    rid_redis *e = E(base);
    pthread_mutex_lock(&e->mu);
    atomic_store(&e->no_waits, 1);
    rid_waiter *w = rid_waitlist_take(&e->wl, NULL, 1, 0);
    pthread_mutex_unlock(&e->mu);
    rid_wake_all(w);
}

/* ---- subscriber ------------------------------------------------------------------------ */

static void on_message(rid_redis *e, const redisReply *m)
{
    if (m->type != REDIS_REPLY_ARRAY || m->elements != 3 ||
        m->element[0]->type != REDIS_REPLY_STRING ||
        strcmp(m->element[0]->str, "message") != 0 ||
        m->element[2]->type != REDIS_REPLY_STRING) {
        return;
    }
    const char *ch = m->element[1]->str, *id = m->element[2]->str;
    pthread_mutex_lock(&e->mu);
    if (strcmp(ch, "ri:cancel") == 0) {
        for (size_t i = 0; i < e->n_workers; i++) {
            if (strcmp(e->workers[i].job_id, id) == 0) {
                atomic_store(&e->workers[i].cancel, 1);
            }
        }
    }
    rid_waiter *w = strcmp(ch, "ri:final") == 0 ? rid_waitlist_take(&e->wl, id, 0, 0) : NULL;
    pthread_mutex_unlock(&e->mu);
    rid_wake_all(w);
}

/* After (re)subscribing: a final message may have been missed while disconnected, so
 * the waiters whose job is final now are woken (the ids are copied, then read unlocked). */
static void recheck_waiters(rid_redis *e)
{
    char ids[64][33];
    size_t n = 0;
    pthread_mutex_lock(&e->mu);
    for (rid_waiter *w = e->wl.head; w && n < 64; w = w->next) {
        snprintf(ids[n++], sizeof ids[0], "%s", w->job->id);
    }
    pthread_mutex_unlock(&e->mu);
    for (size_t i = 0; i < n; i++) {
        if (job_is_final(e, ids[i]) != 1) {
            continue;
        }
        pthread_mutex_lock(&e->mu);
        rid_waiter *w = rid_waitlist_take(&e->wl, ids[i], 0, 0);
        pthread_mutex_unlock(&e->mu);
        rid_wake_all(w);
    }
}

static void *sub_main(void *arg)
{
    rid_redis *e = arg;
    rconn *rc = &e->sub_conn;
    while (!atomic_load(&e->stop)) {
        if (!rc->c) {
            redisContext *c = rconn_get(e, rc);
            redisReply *r = c ? redisCommand(c, "SUBSCRIBE ri:final ri:cancel") : NULL;
            if (!r) {
                if (c) {
                    rconn_drop(rc);
                }
                sleep_s(0.1);
                continue;
            }
            freeReplyObject(r);
            recheck_waiters(e);
        }
        struct pollfd p = {rc->c->fd, POLLIN, 0};
        if (poll(&p, 1, 200) <= 0) {
            continue;
        }
        if (redisBufferRead(rc->c) != REDIS_OK) {
            rconn_drop(rc);
            continue;
        }
        void *reply = NULL;
        while (redisGetReplyFromReader(rc->c, &reply) == REDIS_OK && reply) {
            on_message(e, reply);
            freeReplyObject(reply);
            reply = NULL;
        }
    }
    return NULL;
}

/* ---- workers --------------------------------------------------------------------------- */

/* Sleeps up to s seconds, returning early when the engine stops or drains. */
static void nap(rid_redis *e, double s)
{
    double end = now_s() + s;
    while (now_s() < end && !atomic_load(&e->stop) && !atomic_load(&e->draining)) {
        sleep_s(0.02);
    }
}

static void ensure_group(rid_redis *e, rconn *rc)
{
    const char *argv[] = {"XGROUP", "CREATE", STREAM, GROUP, "0", "MKSTREAM"};
    freeReplyObject(rcmd(e, rc, 6, argv, NULL)); /* BUSYGROUP when it exists: fine */
}

/* One stream entry {job, case} from an XREADGROUP or XAUTOCLAIM entry list. */
static int parse_entry(const redisReply *list, worker *w, size_t *i)
{
    if (!list || list->type != REDIS_REPLY_ARRAY || list->elements == 0) {
        return 0;
    }
    const redisReply *en = list->element[0];
    if (en->type != REDIS_REPLY_ARRAY || en->elements != 2 ||
        en->element[0]->type != REDIS_REPLY_STRING ||
        en->element[1]->type != REDIS_REPLY_ARRAY) {
        return 0;
    }
    const redisReply *f = en->element[1];
    snprintf(w->entry, sizeof w->entry, "%s", en->element[0]->str);
    w->next_id[0] = '\0';
    *i = (size_t)-1;
    for (size_t k = 0; k + 1 < f->elements; k += 2) {
        const char *name = f->element[k]->str, *val = f->element[k + 1]->str;
        if (name && val && strcmp(name, "job") == 0) {
            snprintf(w->next_id, sizeof w->next_id, "%s", val);
        } else if (name && val && strcmp(name, "case") == 0) {
            *i = strtoull(val, NULL, 10);
        }
    }
    return w->next_id[0] && *i != (size_t)-1 ? 1 : -1;
}

/* Takes over one entry idle longer than the visibility timeout, if any. */
static int claim_one(worker *w, size_t *i)
{
    rid_redis *e = w->e;
    char idle[24];
    snprintf(idle, sizeof idle, "%.0f", e->cfg.claim_idle_s * 1000.0);
    const char *argv[] = {"XAUTOCLAIM", STREAM,          GROUP,   w->consumer,
                          idle,         w->claim_cursor, "COUNT", "1"};
    redisReply *r = rcmd(e, &w->conn, 8, argv, NULL);
    int got = 0;
    if (r && r->type == REDIS_REPLY_ARRAY && r->elements >= 2) {
        got = parse_entry(r->element[1], w, i);
        /* the scan goes on from where it stopped (a long PEL is covered), then wraps */
        const redisReply *next = r->element[0];
        snprintf(w->claim_cursor, sizeof w->claim_cursor, "%s",
                 next->type == REDIS_REPLY_STRING ? next->str : "0-0");
    }
    freeReplyObject(r);
    if (got == 1) {
        atomic_fetch_add(&e->claims, 1);
    }
    return got;
}

/* XREADGROUP of one new entry, waiting up to 0.5 s for one. */
static int read_one(worker *w, size_t *i)
{
    const char *argv[] = {"XREADGROUP", "GROUP", GROUP,     w->consumer, "COUNT", "1",
                          "BLOCK",      "500",   "STREAMS", STREAM,      ">"};
    redisReply *r = rcmd(w->e, &w->conn, 11, argv, NULL);
    int got = 0;
    if (r && r->type == REDIS_REPLY_ARRAY && r->elements == 1 &&
        r->element[0]->type == REDIS_REPLY_ARRAY && r->element[0]->elements == 2) {
        got = parse_entry(r->element[0]->element[1], w, i);
    }
    freeReplyObject(r);
    return got;
}

/* XACK + XDEL of an entry that carries nothing to do (job gone or final, bad entry). */
static void ack(worker *w)
{
    const char *a1[] = {"XACK", STREAM, GROUP, w->entry};
    const char *a2[] = {"XDEL", STREAM, w->entry};
    freeReplyObject(rcmd(w->e, &w->conn, 4, a1, NULL));
    freeReplyObject(rcmd(w->e, &w->conn, 3, a2, NULL));
}

/* Refreshes the idle time of the entry in hand, so it is not claimed while it runs. */
static void heartbeat(worker *w)
{
    const char *argv[] = {"XCLAIM", STREAM, GROUP, w->consumer, "0", w->entry, "JUSTID"};
    freeReplyObject(rcmd(w->e, &w->conn, 7, argv, NULL));
}

/* Gives the entry in hand back at shutdown: the attempt is not counted and its idle time
 * is made huge, so the next XAUTOCLAIM of any replica takes it. */
static void hand_back(worker *w, size_t i)
{
    char jk[64], idx[24];
    key_of(jk, sizeof jk, "job", w->next_id);
    snprintf(idx, sizeof idx, "%zu", i);
    const char *keys[] = {jk};
    const char *args[] = {idx};
    freeReplyObject(reval(w->e, &w->conn, lua_handback, 1, keys, 1, args, NULL));
    const char *argv[] = {"XCLAIM", STREAM, GROUP,      w->consumer, "0",
                          w->entry, "IDLE", "86400000", "JUSTID"};
    freeReplyObject(rcmd(w->e, &w->conn, 9, argv, NULL));
}

static int case_should_stop(void *ctx)
{
    worker *w = ctx;
    if (atomic_load(&w->cancel) || atomic_load(&w->e->abort_cases)) {
        return 1;
    }
    double now = now_s();
    if (now > w->deadline) {
        return 1;
    }
    if (now >= w->next_beat) {
        heartbeat(w);
        w->next_beat = now + w->e->cfg.claim_idle_s / 4;
    }
    return 0;
}

/* The parsed request of job id (cached per worker); body is the stored request when the
 * pickup returned it, else it is read. NULL with *pb set when it cannot be had. */
/* Drops the worker's parsed job (request, or inventory with its case cache). */
static void forget_cached(worker *w)
{
    ri_request_free(&w->cached_rq);
    ri_inventory_cases_free(&w->inv_cases);
    ri_inventory_free(&w->cached_inv);
    w->cached_id[0] = '\0';
}

/* Parses job id (a prediction request, or with inventory, its name, an inventory) into the
 * worker's cache; body is the stored body when the pickup returned it, else it is read. 0,
 * or -1 with *pb. */
static int cache_job(worker *w, const char *id, const char *body, size_t len,
                     const char *inventory, ri_api_problem *pb)
{
    forget_cached(w);
    redisReply *r = NULL;
    if (!body || !len) {
        char jk[64];
        key_of(jk, sizeof jk, "job", id);
        const char *argv[] = {"HGET", jk, "body"};
        r = rcmd(w->e, &w->conn, 3, argv, NULL);
        body = r && r->type == REDIS_REPLY_STRING ? r->str : NULL;
        len = body ? r->len : 0;
    }
    if (!body) {
        freeReplyObject(r);
        rid_problem_set(pb, 503, "Service Unavailable", "the job's request could not be read");
        return -1;
    }
    int rc = inventory ? ri_inventory_parse(body, len, inventory, &w->cached_inv, pb)
                       : ri_api_parse(body, len, &w->cached_rq, pb);
    if (rc == 0 && inventory && !(w->inv_cases = ri_inventory_cases_new(w->cached_inv, 0))) {
        rid_problem_set(pb, 500, "Internal error", "out of memory (inventory cache)");
        rc = -1;
    }
#ifdef RID_TEST_HOOKS
    const char *crash =
        getenv("RAILIMPACTD_TEST_CRASH_MARK");               /* NOLINT(concurrency-mt-unsafe) */
    const char *hang = getenv("RAILIMPACTD_TEST_HANG_MARK"); /* NOLINT(concurrency-mt-unsafe) */
    w->cached_hook = crash && *crash && strstr(body, crash) ? 1
                     : hang && *hang && strstr(body, hang)  ? 2
                                                            : 0;
#endif
    freeReplyObject(r);
    if (rc != 0) {
        forget_cached(w);
        return -1;
    }
    snprintf(w->cached_id, sizeof w->cached_id, "%s", id);
    return 0;
}

/* The parsed request of job id (cached per worker). NULL with *pb set when it cannot be
 * had. */
static const ri_request *request_of(worker *w, const char *id, const char *body, size_t len,
                                    ri_api_problem *pb)
{
    if (!(w->cached_rq && strcmp(w->cached_id, id) == 0) &&
        cache_job(w, id, body, len, NULL, pb) != 0) {
        return NULL;
    }
    return w->cached_rq;
}

/* The parsed inventory of job id (cached per worker, with its case cache), or NULL. */
static const ri_inventory *inventory_of(worker *w, const char *id, const char *body, size_t len,
                                        const char *name, ri_api_problem *pb)
{
    if (!(w->cached_inv && strcmp(w->cached_id, id) == 0) &&
        cache_job(w, id, body, len, name && *name ? name : "inventory.json", pb) != 0) {
        return NULL;
    }
    return w->cached_inv;
}

/* Gives the worker's parsed inventory of job id away (NULL if it holds another). */
static ri_inventory *take_inventory(worker *w, const char *id)
{
    ri_inventory *inv = NULL;
    if (w->cached_inv && strcmp(w->cached_id, id) == 0) {
        ri_inventory_cases_free(&w->inv_cases); /* it borrows the inventory */
        inv = w->cached_inv;
        w->cached_inv = NULL;
        forget_cached(w);
    }
    return inv;
}

typedef enum { K_OK, K_FAIL, K_SKIP, K_NONE, K_HANDBACK } case_kind;

static void deadline_problem(const rid_redis *e, ri_api_problem *pb)
{
    char d[200];
    snprintf(d, sizeof d, "the job exceeded its wall-time budget of %g s (--job-deadline-s)",
             e->cfg.job_deadline_s);
    rid_problem_set(pb, 422, "Deadline exceeded", d);
}

static int is_one(const redisReply *r)
{
    return r->type == REDIS_REPLY_STRING && strcmp(r->str, "1") == 0;
}

/* The chunk of an inventory in hand (pickup reply p: its body, kind and cases per chunk):
 * its cases' records as *payload (w->out.payload_len bytes) with the counters the store
 * adds (cases, cache hits, cases computed). No wall-time budget: an inventory has none in
 * the embedded engine either; a dead or stuck worker is covered by the claim. */
static case_kind run_chunk(worker *w, const redisReply *p, char **payload)
{
    ri_api_problem pb;
    memset(&pb, 0, sizeof pb);
    const redisReply *b = p->element[5];
    const ri_inventory *inv =
        inventory_of(w, w->job_id, b->str, b->type == REDIS_REPLY_STRING ? b->len : 0,
                     p->element[8]->str, &pb);
    const size_t per = strtoull(p->element[7]->str ? p->element[7]->str : "0", NULL, 10);
    const size_t cases = inv ? ri_inventory_case_count(inv) : 0, c0 = per * w->idx;
    if (inv && (per == 0 || c0 >= cases)) {
        rid_problem_set(&pb, 500, "Internal error", "a chunk outside its inventory");
        inv = NULL;
    }
    const size_t n = cases - c0 < per ? cases - c0 : per;
    char *recs = inv ? malloc(n * ri_inventory_record_size()) : NULL;
    if (inv && !recs) {
        rid_problem_set(&pb, 500, "Internal error", "out of memory (case records)");
    }
    size_t hits = 0, computed = 0;
    double t0 = now_s();
    w->deadline = t0 + 1e12;
    w->next_beat = t0 + w->e->cfg.claim_idle_s / 4;
    int rc = recs ? ri_inventory_cases_run(w->inv_cases, c0, n, w->wk, case_should_stop, w,
                                           recs, &hits, &computed, &pb)
                  : -1;
    w->untimed += now_s() - t0;
    if (rc == 0) {
        *payload = recs;
        w->out.payload_len = n * ri_inventory_record_size();
        snprintf(w->out.counters, sizeof w->out.counters, "cdone %zu hits %zu computed %zu", n,
                 hits, computed);
        return K_OK;
    }
    free(recs);
    if (recs && case_should_stop(w)) {
        if (atomic_load(&w->e->abort_cases)) {
            return K_HANDBACK;
        }
        if (atomic_load(&w->cancel)) {
            return K_SKIP;
        }
    }
    *payload = problem_encode(&pb);
    return K_FAIL;
}

/* The case in hand from its pickup reply {'run', attempt, cancel, halt, elapsed, body}:
 * computes it when it is to run; *payload is the case JSON or the problem JSON. */
static case_kind run_case(worker *w, const redisReply *p, char **payload)
{
    rid_redis *e = w->e;
    long long att = p->element[1]->integer;
    double elapsed = p->element[4]->str ? strtod(p->element[4]->str, NULL) : 0;
    ri_api_problem pb;
    memset(&pb, 0, sizeof pb);
    if (att > 1) {
        atomic_fetch_add(&e->redeliveries, 1);
    }
    if (att > (long long)e->cfg.max_deliveries) {
        char d[300];
        snprintf(d, sizeof d,
                 "case %zu was delivered %lld times and no worker finished it (each one "
                 "crashed or hung; the limit is --max-deliveries %u)",
                 w->idx, att - 1, e->cfg.max_deliveries);
        rid_problem_set(&pb, 500, "Poison case", d);
        atomic_fetch_add(&e->poisoned, 1);
        *payload = problem_encode(&pb);
        return K_FAIL;
    }
    if (is_one(p->element[2]) || is_one(p->element[3])) {
        return K_SKIP; /* cancelled, or another case failed */
    }
    if (p->element[6]->str && strcmp(p->element[6]->str, "inventory") == 0) {
        return run_chunk(w, p, payload);
    }
    if (elapsed > e->cfg.job_deadline_s) {
        deadline_problem(e, &pb);
        *payload = problem_encode(&pb);
        return K_FAIL;
    }
    const redisReply *b = p->element[5];
    const ri_request *rq =
        request_of(w, w->job_id, b->str, b->type == REDIS_REPLY_STRING ? b->len : 0, &pb);
    if (!rq) {
        *payload = problem_encode(&pb);
        return K_FAIL;
    }
#ifdef RID_TEST_HOOKS
    /* the poison-case tests: case 0 of a marked job kills the replica, or hangs its worker
     * (no stop checks, no heartbeats) until the engine stops */
    if (w->cached_hook == 1 && w->idx == 0) {
        fprintf(stderr, "railimpactd: test hook: SIGKILL on case 0 of job %s\n", w->job_id);
        raise(SIGKILL);
    }
    while (w->cached_hook == 2 && w->idx == 0 && !atomic_load(&e->stop)) {
        sleep_s(0.05);
    }
#endif
    double t0 = now_s();
    w->deadline = t0 + (e->cfg.job_deadline_s - elapsed);
    w->next_beat = t0 + e->cfg.claim_idle_s / 4;
    json_t *out = NULL;
    int rc = ri_api_run_case(rq, w->idx, w->wk, case_should_stop, w, &out, &pb);
    w->untimed += now_s() - t0; /* the heartbeats inside are counted in too: they are rare */
    if (rc == 0 && out) {
        *payload = ri_api_dumps(out);
        json_decref(out);
        return *payload ? K_OK : K_SKIP;
    }
    json_decref(out);
    if (rc != 0 && case_should_stop(w)) {
        if (atomic_load(&e->abort_cases)) {
            return K_HANDBACK;
        }
        if (atomic_load(&w->cancel)) {
            return K_SKIP;
        }
        deadline_problem(e, &pb);
    }
    *payload = problem_encode(&pb);
    return K_FAIL;
}

/* The case objects of job id, in case order, from ri:res (new reference; NULL if not all
 * could be read). */
static json_t *stored_cases(worker *w, const char *id, size_t total)
{
    char rk[64];
    key_of(rk, sizeof rk, "res", id);
    const char *argv[] = {"HGETALL", rk};
    redisReply *r = rcmd(w->e, &w->conn, 2, argv, NULL);
    json_t *cases = json_array();
    for (size_t i = 0; cases && i < total; i++) {
        json_array_append_new(cases, json_null());
    }
    size_t n = 0;
    for (size_t k = 0; cases && r && r->type == REDIS_REPLY_ARRAY && k + 1 < r->elements;
         k += 2) {
        size_t i = strtoull(r->element[k]->str, NULL, 10);
        const redisReply *v = r->element[k + 1];
        json_t *c = i < total && v->len ? json_loadb(v->str, v->len, 0, NULL) : NULL;
        if (c && json_array_set_new(cases, i, c) == 0) {
            n++;
        }
    }
    freeReplyObject(r);
    if (n != total) {
        json_decref(cases);
        return NULL;
    }
    return cases;
}

/* Inventory id is complete: its result from the stored chunks (this worker's parsed
 * inventory when it has it), held by this replica for the tables; returns its summary JSON
 * (malloc'd), or NULL with *pb (503: retry later). started: the Redis time of its first
 * pickup (s), for the summary's elapsed_s. */
static char *inventory_summary(worker *w, const char *id, const char *started,
                               ri_api_problem *pb)
{
    struct timespec now;
    clock_gettime(CLOCK_REALTIME, &now);
    double t0 = started ? strtod(started, NULL) : 0;
    double elapsed = (double)now.tv_sec + 1e-9 * (double)now.tv_nsec - t0;
    rid_inv_done *d = build_done(w->e, &w->conn, id, take_inventory(w, id),
                                 t0 > 0 && elapsed > 0 ? elapsed : 0, pb);
    if (!d) {
        return NULL;
    }
    json_t *v = ri_inventory_summary(d->result);
    char *sum = v ? ri_api_dumps(v) : NULL;
    json_decref(v);
    rid_inv_done *held = done_put(w->e, d);
    rid_inv_done_unref(&held);
    if (!sum) {
        rid_problem_set(pb, 500, "Internal error", "out of memory (inventory summary)");
    }
    return sum;
}

/* Job id is complete (entry: the one whose store made it so): builds its final state as
 * the memory engine does (cancel first, then the first failure, else the response over
 * the stored case objects), then finalises it and acks the entry. */
static void complete_job(worker *w, const char *id, const char *entry)
{
    rid_redis *e = w->e;
    char jk[64];
    key_of(jk, sizeof jk, "job", id);
    const char *argv[] = {"HMGET", jk, "cancel", "halt", "problem", "total", "kind", "started"};
    redisReply *r = rcmd(e, &w->conn, 8, argv, NULL);
    if (!r || r->type != REDIS_REPLY_ARRAY || r->elements != 6) {
        freeReplyObject(r);
        return; /* the entry stays pending: claimed and completed later */
    }
    ri_api_problem pb;
    memset(&pb, 0, sizeof pb);
    rid_job_state st = RID_JOB_DONE;
    char *result = NULL;
    const int inventory = fstr(r, 4) && strcmp(fstr(r, 4), "inventory") == 0;
    if (is_one(r->element[0])) {
        cancel_problem(&pb, inventory);
        st = RID_JOB_CANCELLED;
    } else if (is_one(r->element[1])) {
        const redisReply *p = r->element[2];
        problem_decode(p->str ? p->str : "", p->str ? p->len : 0, &pb);
        st = RID_JOB_FAILED;
    } else if (inventory) {
        result = inventory_summary(w, id, fstr(r, 5), &pb);
        if (!result && pb.status == 503) {
            freeReplyObject(r);
            return; /* Redis went away: left pending, retried by a claim */
        }
        st = result ? RID_JOB_DONE : RID_JOB_FAILED;
    } else {
        size_t total = strtoull(r->element[3]->str ? r->element[3]->str : "0", NULL, 10);
        json_t *cases = stored_cases(w, id, total);
        const ri_request *rq = cases ? request_of(w, id, NULL, 0, &pb) : NULL;
        json_t *resp = rq ? ri_api_response(rq, cases) : NULL;
        result = resp ? ri_api_dumps(resp) : NULL;
        json_decref(resp);
        json_decref(cases);
        if (!result) {
            freeReplyObject(r);
            return; /* Redis went away or out of memory: left pending, retried by a claim */
        }
    }
    freeReplyObject(r);
    finalize(e, &w->conn, id, st, result, result ? strlen(result) : 0,
             st == RID_JOB_DONE ? NULL : &pb, entry);
    free(result);
}

static const char *const kind_names[] = {"ok", "fail", "skip", "none"};

/* Takes the case whose entry was just read (w->next_id, w->entry): it is in hand, and its
 * job is the subscriber's cancel target while it runs. */
static void take_case(worker *w, size_t i)
{
    rid_redis *e = w->e;
    pthread_mutex_lock(&e->mu);
    snprintf(w->job_id, sizeof w->job_id, "%s", w->next_id);
    atomic_store(&w->cancel, 0);
    e->busy++;
    pthread_mutex_unlock(&e->mu);
    w->idx = i;
}

/* The case is no longer in hand (its outcome stored, or it was acked or handed back). */
static void put_down(worker *w)
{
    rid_redis *e = w->e;
    pthread_mutex_lock(&e->mu);
    if (--e->busy == 0) {
        pthread_cond_broadcast(&e->idle_cv);
    }
    pthread_mutex_unlock(&e->mu);
}

/* After the store of w->out (reply elements {complete, first}): counts it, finalises the
 * job when it became complete, and puts the case down. r NULL: not stored (Redis away;
 * the entry stays pending and is claimed later). */
static void stored(worker *w, const redisReply *complete, const redisReply *first)
{
    if (complete && first && complete->type == REDIS_REPLY_INTEGER) {
        if (first->integer == 1 && w->out.kind == K_OK) {
            rid_metrics_cases(1);
        }
        if (complete->integer == 1) {
            complete_job(w, w->out.job_id, w->out.entry);
        }
    }
    free(w->out.payload);
    memset(&w->out, 0, sizeof w->out);
    put_down(w);
}

/* A failure worth retrying: Redis away, or loading its AOF after a restart. */
static int transient(const redisReply *r)
{
    return !r || (r->type == REDIS_REPLY_ERROR && r->str &&
                  (strncmp(r->str, "LOADING", 7) == 0 || strncmp(r->str, "BUSY", 4) == 0));
}

/* Stores w->out on its own (before a claim, or at the worker's exit: final != 0, when a
 * failure drops it; otherwise a transient failure keeps it for the next attempt). */
static void flush(worker *w, int final)
{
    if (!w->out.has) {
        return;
    }
    char jk[64], rk[64], idx[24];
    key_of(jk, sizeof jk, "job", w->out.job_id);
    key_of(rk, sizeof rk, "res", w->out.job_id);
    snprintf(idx, sizeof idx, "%zu", w->out.idx);
    const char *keys[] = {jk, rk};
    const char *args[] = {idx, kind_names[w->out.kind], w->out.payload ? w->out.payload : "",
                          w->out.entry, w->out.counters};
    const size_t lens[] = {strlen(idx), strlen(args[1]), w->out.payload_len,
                           strlen(w->out.entry), strlen(w->out.counters)};
    redisReply *r = reval(w->e, &w->conn, lua_store, 2, keys, 5, args, lens);
    int ok = r && r->type == REDIS_REPLY_ARRAY && r->elements == 2;
    if (r && !ok) {
        fprintf(stderr, "railimpactd: redis store: %s\n", r->str ? r->str : "?");
    }
    if (ok || final || !transient(r)) {
        stored(w, ok ? r->element[0] : NULL, ok ? r->element[1] : NULL);
    }
    freeReplyObject(r);
}

/* Acts on the pickup reply p of the case in hand: runs it and keeps its outcome in w->out
 * (stored by the next step or flush), or acks / hands it back at once. */
static void handle_pickup(worker *w, const redisReply *p)
{
    const char *what =
        p && p->type == REDIS_REPLY_ARRAY && p->elements >= 1 ? p->element[0]->str : NULL;
    case_kind k = K_NONE;
    char *payload = NULL;
    if (!what) {
        put_down(w); /* Redis away: the entry stays pending */
        return;
    }
    if (strcmp(what, "run") == 0 && !w->wk) {
        put_down(w); /* no workspace here: left pending for another worker */
        return;
    }
    if (strcmp(what, "run") == 0 && p->elements == 9) {
        k = run_case(w, p, &payload);
    } else if (strcmp(what, "stored") != 0) {
        ack(w); /* job gone or final, or an entry that is not ours to understand */
        put_down(w);
        return;
    }
    pthread_mutex_lock(&w->e->mu);
    w->job_id[0] = '\0'; /* computed: no longer a cancel target */
    pthread_mutex_unlock(&w->e->mu);
    if (k == K_HANDBACK) {
        hand_back(w, w->idx);
        put_down(w);
        return;
    }
    w->out.has = 1;
    snprintf(w->out.job_id, sizeof w->out.job_id, "%s", w->next_id);
    snprintf(w->out.entry, sizeof w->out.entry, "%s", w->entry);
    w->out.idx = w->idx;
    w->out.kind = k;
    w->out.payload = payload;
    if (payload && !w->out.payload_len) {
        w->out.payload_len = strlen(payload);
    }
}

/* Picks up the entry just claimed or read with a blocking read (its own round trip). */
static void pickup_read(worker *w, size_t i)
{
    char jk[64], rk[64], idx[24];
    key_of(jk, sizeof jk, "job", w->next_id);
    key_of(rk, sizeof rk, "res", w->next_id);
    snprintf(idx, sizeof idx, "%zu", i);
    const char *keys[] = {jk, rk};
    const char *args[] = {idx, strcmp(w->cached_id, w->next_id) == 0 ? "0" : "1"};
    take_case(w, i);
    redisReply *p = reval(w->e, &w->conn, lua_pickup, 2, keys, 2, args, NULL);
    handle_pickup(w, p);
    freeReplyObject(p);
}

/* One round trip: stores w->out and reads + picks up the next entry (lua_step). Returns 1
 * when a case was taken, 0 when the stream had nothing new, -1 when Redis is away. */
static int step(worker *w)
{
    char idx[24];
    snprintf(idx, sizeof idx, "%zu", w->out.idx);
    const char *args[] = {w->consumer,
                          w->cached_id,
                          w->out.job_id,
                          idx,
                          kind_names[w->out.kind],
                          w->out.payload ? w->out.payload : "",
                          w->out.entry,
                          w->out.counters};
    size_t lens[8];
    for (int i = 0; i < 8; i++) {
        lens[i] = i == 5 ? w->out.payload_len : strlen(args[i]); /* 5: maybe binary */
    }
    const char *keys[] = {STREAM};
    redisReply *r = reval(w->e, &w->conn, lua_step, 1, keys, w->out.has ? 8 : 2, args, lens);
    int ok = r && r->type == REDIS_REPLY_ARRAY && r->elements >= 2;
    if (r && !ok) {
        fprintf(stderr, "railimpactd: redis step: %s\n", r->str ? r->str : "?");
    }
    if (w->out.has && (ok || !transient(r))) {
        stored(w, ok ? r->element[0] : NULL, ok ? r->element[1] : NULL);
    } /* else kept: stored by the next attempt (the case is not computed again) */
    int took = ok && r->elements == 6 && r->element[2]->type == REDIS_REPLY_STRING &&
               r->element[3]->type == REDIS_REPLY_STRING;
    if (took) {
        snprintf(w->entry, sizeof w->entry, "%s", r->element[2]->str);
        snprintf(w->next_id, sizeof w->next_id, "%s", r->element[3]->str);
        take_case(w, strtoull(r->element[4]->str ? r->element[4]->str : "0", NULL, 10));
        handle_pickup(w, r->element[5]);
    }
    freeReplyObject(r);
    return took ? 1 : (ok ? 0 : -1);
}

/* The next case: a claimed one when a claim is due, else the next new entry (one round
 * trip with the store of the previous outcome), else a blocking read (whose wait is not
 * the engine's time). Returns 1 when a case was handled. */
static int next_case(worker *w)
{
    size_t i = 0;
    if (now_s() - w->last_claim >= w->e->cfg.claim_every_s) {
        w->last_claim = now_s();
        flush(w, 0);
        int got = w->out.has ? 0 : claim_one(w, &i);
        if (got == 1) {
            pickup_read(w, i);
            return 1;
        }
        if (got < 0) {
            ack(w); /* an entry that is not ours to understand */
        }
    }
    int got = step(w);
    if (got != 0) {
        if (got < 0) {
            nap(w->e, 0.1); /* Redis away or loading: a little later */
        }
        return got > 0;
    }
    double t = now_s();
    got = read_one(w, &i);
    w->untimed += now_s() - t;
    if (got < 0) {
        ack(w); /* an entry that is not ours to understand */
    } else if (got == 1) {
        pickup_read(w, i);
    }
    return got == 1;
}

static void *worker_main(void *arg)
{
    worker *w = arg;
    rid_redis *e = w->e;
    redisContext *grouped = NULL;
    while (!atomic_load(&e->stop) && !atomic_load(&e->draining)) {
        redisContext *c = rconn_get(e, &w->conn);
        if (!c) {
            nap(e, 0.1);
            continue;
        }
        if (c != grouped) {
            ensure_group(e, &w->conn);
            grouped = w->conn.c;
        }
        double t0 = now_s();
        w->untimed = 0;
        if (next_case(w)) {
            /* the engine's own time for a case: everything but the computation and waits */
            double spent = now_s() - t0 - w->untimed;
            atomic_fetch_add(&e->worker_redis_us, (unsigned long)(spent > 0 ? spent * 1e6 : 0));
            atomic_fetch_add(&e->cases_handled, 1);
        }
    }
    flush(w, 1);
    return NULL;
}

/* ---- timer: waiter deadlines, health, gauges --------------------------------------------- */

static size_t int_reply(const redisReply *r)
{
    return r && r->type == REDIS_REPLY_INTEGER && r->integer > 0 ? (size_t)r->integer : 0;
}

/* PING (round-trip time, readiness), XLEN and the pending count, once a second. */
static void probe(rid_redis *e)
{
    rconn *rc = &e->timer_conn;
    const char *ping[] = {"PING"};
    double t0 = now_s();
    redisReply *r = rcmd(e, rc, 1, ping, NULL);
    int ok = reply_ok(r);
    freeReplyObject(r);
    atomic_store(&e->up, ok);
    if (!ok) {
        return;
    }
    atomic_store(&e->rtt_us, (long)((now_s() - t0) * 1e6));
    const char *xlen[] = {"XLEN", STREAM};
    r = rcmd(e, rc, 2, xlen, NULL);
    atomic_store(&e->stream_len, int_reply(r));
    freeReplyObject(r);
    const char *xp[] = {"XPENDING", STREAM, GROUP};
    r = rcmd(e, rc, 3, xp, NULL);
    atomic_store(&e->pending, r && r->type == REDIS_REPLY_ARRAY && r->elements >= 1
                                  ? int_reply(r->element[0])
                                  : 0);
    freeReplyObject(r);
}

/* Removes the consumers of dead or stopped replicas (lua_reap). */
static void reap_consumers(rid_redis *e)
{
    char idle[24];
    snprintf(idle, sizeof idle, "%.0f", e->cfg.reap_idle_s * 1000.0);
    const char *keys[] = {STREAM};
    const char *args[] = {GROUP, idle};
    redisReply *r = reval(e, &e->timer_conn, lua_reap, 1, keys, 2, args, NULL);
    atomic_fetch_add(&e->reaped, int_reply(r));
    freeReplyObject(r);
}

/* Renews the leases of the callback deliveries this replica holds (batches of 24 ids). */
static void renew_callbacks(rid_redis *e)
{
    pthread_mutex_lock(&e->mu);
    size_t n = e->n_held;
    char(*ids)[33] = n ? malloc(n * sizeof *ids) : NULL;
    if (ids) {
        memcpy((void *)ids, (const void *)e->held, n * sizeof *ids);
    }
    pthread_mutex_unlock(&e->mu);
    char lease[32];
    snprintf(lease, sizeof lease, "%.3f", e->cfg.cb_lease_s);
    const char *keys[] = {"ri:cbq", "ri:cbowner"};
    for (size_t i = 0; ids && i < n; i += 24) {
        const char *args[26] = {e->name, lease};
        int na = 2;
        for (size_t k = i; k < n && k < i + 24; k++) {
            args[na++] = ids[k];
        }
        freeReplyObject(reval(e, &e->timer_conn, lua_cb_renew, 2, keys, na, args, NULL));
    }
    free((void *)ids);
}

/* Takes over the callback deliveries whose holder stopped renewing them (it died): each is
 * resumed here from the attempts it recorded (at most 16 a second). */
static void take_callbacks(rid_redis *e)
{
    char lease[32];
    snprintf(lease, sizeof lease, "%.3f", e->cfg.cb_lease_s);
    const char *keys[] = {"ri:cbq", "ri:cbowner"};
    const char *args[] = {e->name, lease};
    for (int k = 0; k < 16; k++) {
        redisReply *r = reval(e, &e->timer_conn, lua_cb_take, 2, keys, 2, args, NULL);
        int more = r && r->type == REDIS_REPLY_ARRAY && r->elements >= 2;
        if (more && r->elements == 8) {
            const char *id = fstr(r, 0);
            rid_job_state st = state_of(fstr(r, 3));
            ri_api_problem pb;
            memset(&pb, 0, sizeof pb);
            if ((st == RID_JOB_FAILED || st == RID_JOB_CANCELLED) && r->element[7]->len) {
                problem_decode(r->element[7]->str, r->element[7]->len, &pb);
            }
            atomic_fetch_add(&e->cb_taken, 1);
            fprintf(stderr, "railimpactd: taking over the callback of job %s\n", id);
            hand_over(e, &e->timer_conn, id, st, &pb, fstr(r, 1), count_of(r->element[5]),
                      count_of(r->element[6]), fstr(r, 4), strtod(fstr(r, 2), NULL));
        }
        freeReplyObject(r);
        if (!more) {
            break;
        }
    }
}

static void *timer_main(void *arg)
{
    rid_redis *e = arg;
    double next_probe = 0, next_reap = now_s() + e->cfg.claim_idle_s;
    pthread_mutex_lock(&e->mu);
    while (!atomic_load(&e->stop)) {
        double now = now_s();
        if (now >= next_probe) {
            pthread_mutex_unlock(&e->mu);
            probe(e);
            if (atomic_load(&e->up) && e->cfg.on_final) {
                renew_callbacks(e);
                take_callbacks(e);
            }
            if (now >= next_reap && atomic_load(&e->up)) {
                reap_consumers(e);
                next_reap = now + e->cfg.claim_idle_s;
            }
            pthread_mutex_lock(&e->mu);
            next_probe = now_s() + 1.0;
            continue;
        }
        double next = rid_waitlist_next_deadline(&e->wl, next_probe);
        if (next > now) {
            struct timespec ts = rid_abs_time(next);
            pthread_cond_timedwait(&e->timer_cv, &e->mu, &ts);
            continue;
        }
        rid_waiter *due = rid_waitlist_take(&e->wl, NULL, 0, now);
        pthread_mutex_unlock(&e->mu);
        rid_wake_all(due);
        pthread_mutex_lock(&e->mu);
    }
    pthread_mutex_unlock(&e->mu);
    return NULL;
}

/* ---- lifetime -------------------------------------------------------------------------------
 */

static int parse_url(const char *url, rid_redis_config *cfg)
{
    const char *p = url;
    if (strncmp(p, "redis://", 8) != 0) {
        return -1;
    }
    p += 8;
    const char *colon = strrchr(p, ':');
    const char *slash = strchr(p, '/');
    size_t hlen = colon ? (size_t)(colon - p) : (slash ? (size_t)(slash - p) : strlen(p));
    if (hlen == 0 || hlen >= sizeof cfg->host || (slash && colon && slash < colon)) {
        return -1;
    }
    memcpy(cfg->host, p, hlen);
    cfg->host[hlen] = '\0';
    cfg->port = 6379;
    cfg->db = 0;
    char *end = NULL;
    if (colon) {
        unsigned long v = strtoul(colon + 1, &end, 10);
        if (end == colon + 1 || v == 0 || v > 65535 || (*end && *end != '/')) {
            return -1;
        }
        cfg->port = (unsigned)v;
    }
    if (slash) {
        unsigned long v = strtoul(slash + 1, &end, 10);
        if (end == slash + 1 || *end || v > 15) {
            return -1;
        }
        cfg->db = (unsigned)v;
    }
    return 0;
}

static int init_sync(rid_redis *e)
{
    pthread_condattr_t ca;
    if (pthread_condattr_init(&ca) != 0) {
        return -1;
    }
    pthread_condattr_setclock(&ca, CLOCK_MONOTONIC);
    int rc = pthread_mutex_init(&e->mu, NULL) | pthread_cond_init(&e->pool_cv, &ca) |
             pthread_cond_init(&e->timer_cv, &ca) | pthread_cond_init(&e->idle_cv, &ca);
    pthread_condattr_destroy(&ca);
    return rc ? -1 : 0;
}

static int start_workers(rid_redis *e)
{
    char host[64] = "host";
    gethostname(host, sizeof host - 1);
    e->workers = calloc(e->cfg.workers, sizeof *e->workers);
    if (!e->workers) {
        return -1;
    }
    for (; e->n_workers < e->cfg.workers; e->n_workers++) {
        worker *w = &e->workers[e->n_workers];
        w->e = e;
        w->index = (unsigned)e->n_workers;
        w->wk = ri_api_worker_new();
        rid_engine_warm(w->wk); /* before the daemon listens (engine.h) */
        atomic_init(&w->cancel, 0);
        snprintf(w->claim_cursor, sizeof w->claim_cursor, "0-0");
        snprintf(w->consumer, sizeof w->consumer, "%s-%ld-%u", host, (long)getpid(), w->index);
        if (pthread_create(&w->thread, NULL, worker_main, w) != 0) {
            ri_api_worker_free(&w->wk);
            return -1;
        }
    }
    return 0;
}

static void rr_free(rid_engine *base)
{
    rid_redis *e = E(base);
    atomic_store(&e->stop, 1);
    atomic_store(&e->abort_cases, 1);
    pthread_mutex_lock(&e->mu);
    pthread_cond_broadcast(&e->timer_cv);
    pthread_mutex_unlock(&e->mu);
    for (size_t i = 0; i < e->n_workers; i++) {
        pthread_join(e->workers[i].thread, NULL);
        ri_api_worker_free(&e->workers[i].wk);
        forget_cached(&e->workers[i]);
        rconn_drop(&e->workers[i].conn);
    }
    if (e->sub_started) {
        pthread_join(e->sub, NULL);
    }
    if (e->timer_started) {
        pthread_join(e->timer, NULL);
    }
    for (size_t i = 0; i < N_HTTP_CONNS; i++) {
        rconn_drop(&e->http[i]);
    }
    rconn_drop(&e->sub_conn);
    rconn_drop(&e->timer_conn);
    free(e->workers);
    for (size_t i = 0; i < N_DONE; i++) {
        rid_inv_done_unref(&e->done[i]);
    }
    free((void *)e->held);
    pthread_mutex_destroy(&e->mu);
    pthread_cond_destroy(&e->pool_cv);
    pthread_cond_destroy(&e->timer_cv);
    pthread_cond_destroy(&e->idle_cv);
    free(e);
}

/* The engine's settings from the daemon's: the visibility timeout defaults to the
 * per-case budget (the job deadline) bounded to [5, 60] s — a live worker refreshes its
 * entry every quarter of it, so it only needs to outlast a stall, not a whole case. */
static void settings(const rid_engine_config *cfg, rid_redis_config *rc)
{
    rc->workers = cfg->workers;
    rc->retain_count = cfg->retain_count;
    rc->retain_seconds = cfg->retain_seconds;
    rc->retain_bytes = cfg->retain_bytes;
    rc->job_deadline_s = cfg->job_deadline_s;
    rc->retain_min_s = cfg->retain_min_s;
    double idle =
        cfg->job_deadline_s < 5 ? 5 : (cfg->job_deadline_s > 60 ? 60 : cfg->job_deadline_s);
    rc->claim_idle_s = cfg->claim_idle_s > 0 ? cfg->claim_idle_s : idle;
    rc->claim_every_s = rc->claim_idle_s / 4 < 1.0 ? rc->claim_idle_s / 4 : 1.0;
    rc->reap_idle_s = 5 * rc->claim_idle_s;
    rc->cb_lease_s = 2 * rc->claim_idle_s;
    rc->max_deliveries = cfg->max_deliveries ? cfg->max_deliveries : 3;
    rc->inventory_retain = cfg->inventory_retain;
    rc->inv_tmp_dir = cfg->inventory_tmp_dir;
    rc->max_stream_len = (size_t)cfg->queue_capacity * 1000;
    rc->command_timeout_s = 2.0;
    rc->on_final = cfg->on_final;
    rc->on_final_ctx = cfg->on_final_ctx;
}

rid_engine *rid_engine_redis_new(const rid_engine_config *cfg, char *err, size_t err_cap)
{
    rid_redis_config rc;
    memset(&rc, 0, sizeof rc);
    if (parse_url(cfg->queue, &rc) != 0) {
        snprintf(err, err_cap, "--queue %.200s: expected redis://HOST:PORT[/DB] (DB 0-15)",
                 cfg->queue);
        return NULL;
    }
    settings(cfg, &rc);
    rid_redis *e = calloc(1, sizeof *e);
    if (!e || init_sync(e) != 0) {
        free(e);
        snprintf(err, err_cap, "cannot initialise the Redis engine");
        return NULL;
    }
    e->base.type = &redis_type;
    e->cfg = rc;
    char host[64] = "host";
    gethostname(host, sizeof host - 1);
    snprintf(e->name, sizeof e->name, "%s-%ld", host, (long)getpid());
    if (start_workers(e) != 0 || pthread_create(&e->sub, NULL, sub_main, e) != 0) {
        snprintf(err, err_cap, "cannot start the Redis engine's threads");
        rr_free(&e->base);
        return NULL;
    }
    e->sub_started = 1;
    if (pthread_create(&e->timer, NULL, timer_main, e) != 0) {
        snprintf(err, err_cap, "cannot start the Redis engine's timer");
        rr_free(&e->base);
        return NULL;
    }
    e->timer_started = 1;
    return &e->base;
}

static int rr_draining(rid_engine *base)
{
    return atomic_load(&E(base)->draining);
}

static void rr_set_draining(rid_engine *base)
{
    atomic_store(&E(base)->draining, 1);
}

static int rr_ready(rid_engine *base, char *why, size_t why_cap)
{
    rid_redis *e = E(base);
    if (atomic_load(&e->up)) {
        return 1;
    }
    if (why && why_cap) {
        snprintf(why, why_cap, "the job store (Redis at %s:%u) is unreachable", e->cfg.host,
                 e->cfg.port);
    }
    return 0;
}

static void rr_cut_drain(rid_engine *base)
{
    rid_redis *e = E(base);
    atomic_store(&e->abort_cases, 1);
    pthread_mutex_lock(&e->mu);
    pthread_cond_broadcast(&e->idle_cv);
    pthread_mutex_unlock(&e->mu);
}

/* Waits (mu held) for the workers to put down their cases, until deadline. */
static void wait_idle(rid_redis *e, double deadline, int cuttable)
{
    while (e->busy > 0 && now_s() < deadline && !(cuttable && atomic_load(&e->abort_cases))) {
        struct timespec ts = rid_abs_time(deadline);
        pthread_cond_timedwait(&e->idle_cv, &e->mu, &ts);
    }
}

/* Shutdown: no new entries are read; the cases in hand get timeout_s, then are stopped and
 * handed back. The jobs themselves stay in Redis for the other replicas. */
static int rr_drain(rid_engine *base, double timeout_s)
{
    rid_redis *e = E(base);
    atomic_store(&e->draining, 1);
    pthread_mutex_lock(&e->mu);
    wait_idle(e, now_s() + timeout_s, 1);
    atomic_store(&e->abort_cases, 1);
    wait_idle(e, now_s() + 10.0, 0);
    int rc = e->busy == 0 ? 0 : -1;
    pthread_mutex_unlock(&e->mu);
    return rc;
}

static void rr_gauges(rid_engine *base, rid_gauges *g)
{
    rid_redis *e = E(base);
    memset(g, 0, sizeof *g);
    size_t len = atomic_load(&e->stream_len), pend = atomic_load(&e->pending);
    pthread_mutex_lock(&e->mu);
    g->workers = e->n_workers;
    g->workers_busy = e->busy;
    g->waiters = e->wl.n;
    pthread_mutex_unlock(&e->mu);
    g->queued_cases = len > pend ? len - pend : 0;
    g->queue_capacity = e->cfg.max_stream_len;
    g->draining = atomic_load(&e->draining);
}

static void rr_metrics(rid_engine *base, rid_strbuf *b)
{
    rid_redis *e = E(base);
    static const struct {
        const char *name, *type, *help;
    } m[] = {
        {"railimpactd_redis_up", "gauge", "1 when the last PING of Redis succeeded."},
        {"railimpactd_redis_rtt_seconds", "gauge", "Round-trip time of the last PING."},
        {"railimpactd_redis_stream_length", "gauge",
         "Entries in ri:cases (waiting + pending)."},
        {"railimpactd_redis_pending_entries", "gauge",
         "Entries delivered and not acknowledged."},
        {"railimpactd_redis_claims_total", "counter", "Entries taken over with XAUTOCLAIM."},
        {"railimpactd_redis_redeliveries_total", "counter", "Cases picked up more than once."},
        {"railimpactd_redis_poison_cases_total", "counter",
         "Cases failed at the delivery limit."},
        {"railimpactd_redis_worker_seconds_total", "counter",
         "Workers' time per case outside the computation (Redis calls, result assembly)."},
        {"railimpactd_redis_cases_handled_total", "counter",
         "Stream entries handled by workers."},
        {"railimpactd_redis_consumers_removed_total", "counter",
         "Consumers of dead or stopped replicas removed from the group by this replica."},
        {"railimpactd_redis_inventory_builds_total", "counter",
         "Done inventories' results built by this replica (at completion, or for a table)."},
        {"railimpactd_redis_callbacks_taken_over_total", "counter",
         "Callback deliveries of a dead replica resumed by this replica."},
    };
    double v[] = {(double)atomic_load(&e->up),
                  (double)atomic_load(&e->rtt_us) * 1e-6,
                  (double)atomic_load(&e->stream_len),
                  (double)atomic_load(&e->pending),
                  (double)atomic_load(&e->claims),
                  (double)atomic_load(&e->redeliveries),
                  (double)atomic_load(&e->poisoned),
                  (double)atomic_load(&e->worker_redis_us) * 1e-6,
                  (double)atomic_load(&e->cases_handled),
                  (double)atomic_load(&e->reaped),
                  (double)atomic_load(&e->inv_builds),
                  (double)atomic_load(&e->cb_taken)};
    for (size_t i = 0; i < sizeof m / sizeof m[0]; i++) {
        sb_printf(b, "# HELP %s %s\n# TYPE %s %s\n%s %.9g\n", m[i].name, m[i].help, m[i].name,
                  m[i].type, m[i].name, v[i]);
    }
}

static const rid_engine_type redis_type = {
    .name = "redis",
    .submit = rr_submit,
    .find = rr_find,
    .job_free = rr_job_free,
    .view = rr_view,
    .set_callback = rr_set_callback,
    .cancel = rr_cancel,
    .wait = rr_wait,
    .unwait = rr_unwait,
    .ready = rr_ready,
    .set_draining = rr_set_draining,
    .draining = rr_draining,
    .drain = rr_drain,
    .cut_drain = rr_cut_drain,
    .release_waiters = rr_release_waiters,
    .gauges = rr_gauges,
    .metrics = rr_metrics,
    .free = rr_free,
    .inv_submit = rr_inv_submit,
    .inv_find = rr_inv_find,
    .inv_view = rr_inv_view,
    .inv_result = rr_inv_result,
};
