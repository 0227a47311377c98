/* cluster_harness.h — a real local cluster for the tests: scripts/cluster.sh starts one
 * redis-server (AOF), N railimpactd replicas on the Redis engine and HAProxy on loopback
 * ports in a temporary directory and records every PID there; these helpers drive it
 * (stop / restart redis, signal and restart replicas, read their exit status) and look
 * into Redis with hiredis. Every wait is bounded. */
#ifndef RI_CLUSTER_HARNESS_H
#define RI_CLUSTER_HARNESS_H

#include <sys/types.h>

#include "http_harness.h"

#define CL_MAX_REPLICAS 8

typedef struct cl_cluster {
    char dir[256];
    unsigned n, redis_port;
    const char *const *env;             /* the replicas' extra environment, kept for restarts */
    ht_daemon proxy;                    /* HAProxy, as a base URL for ht_request */
    ht_daemon replica[CL_MAX_REPLICAS]; /* replica k+1 (pid and port) */
} cl_cluster;

/* 1 when redis-server and haproxy are on PATH; else 0 after printing the SKIP line (the
 * test then exits 77). */
int cl_available(void);
/* Starts n replicas with the NULL-terminated daemon arguments; env (may be NULL) is a
 * NULL-terminated list of NAME=value added to the replicas' environment. 0 on success. */
int cl_start(cl_cluster *c, unsigned n, const char *const *args, const char *const *env);
/* Stops everything and removes the directory. */
void cl_stop(cl_cluster *c);
/* Runs "cluster.sh <cmd> [k]" on c (redis-stop, redis-start, replica-start). 0 on success. */
int cl_run(cl_cluster *c, const char *cmd, unsigned k);
/* Re-reads replica k's PID after a replica-start. */
int cl_refresh(cl_cluster *c, unsigned k);
/* Exit status of replica k (1-based) once it ended, waiting up to timeout_s: its code,
 * 128+signal when killed, -1 if it is still running. */
int cl_exit_status(const cl_cluster *c, unsigned k, double timeout_s);
/* Waits until every replica answers /readyz 200 and HAProxy forwards (bounded). */
int cl_wait_ready(const cl_cluster *c, double timeout_s);

/* Redis: an integer reply of the command (e.g. "XLEN ri:cases"), -1 on failure. */
long long cl_redis_int(const cl_cluster *c, const char *command);
/* Redis: a string reply of the command (e.g. "HGET ri:cbowner ID") into out; 0 if one came. */
int cl_redis_str(const cl_cluster *c, const char *command, char *out, size_t n);
/* The replica (1-based) whose process has this PID, 0 if none. */
unsigned cl_replica_of(const cl_cluster *c, pid_t pid);
/* Consumers in the group ri:workers; with pid > 0, only those of that replica process
 * (their names carry its PID). Redis 7 creates a consumer at its first delivered entry.
 * -1 on failure. */
long long cl_consumers(const cl_cluster *c, pid_t pid);
/* The id (into id[33]) of the job whose stored request contains needle; 0 if one does. For
 * a submission whose answer was lost (the replica died after storing the job). */
int cl_job_with(const cl_cluster *c, const char *needle, char id[33]);
/* Entries pending for the consumers of replica k (their names carry its PID). */
long long cl_pending_of(const cl_cluster *c, unsigned k);

/* Waits (bounded) until ri:cases is empty: no entry of an earlier job is left that a
 * replica could be holding. 0 when it is. */
int cl_wait_stream_empty(const cl_cluster *c, double timeout_s);
/* Before a kill of replica k: waits (bounded) until ri:cases is empty (the entry the
 * victim will hold is of the next job, not one left by an earlier test) and returns the
 * claims of the other replicas (railimpactd_redis_claims_total), -1 if it never emptied. */
double cl_claims_before_kill(const cl_cluster *c, unsigned k);
/* Freezes replica k (SIGSTOP) at a moment it holds a pending entry (retried, bounded),
 * then kills it (SIGKILL) and waits for its exit: 0 when it died holding one. */
int cl_kill9_holding(const cl_cluster *c, unsigned k);

/* A /metrics sample of replica k (e.g. "railimpactd_workers_busy"); -1 if unavailable. */
double cl_metric(const cl_cluster *c, unsigned k, const char *name);
/* Sum over the live replicas of a sample (e.g. "railimpactd_redis_claims_total"). */
double cl_metric_sum(const cl_cluster *c, const char *name);
/* The same without replica skip (1-based): the replicas that survive a kill of skip, so
 * that the sum after the kill can be compared with the one before. */
double cl_metric_sum_except(const cl_cluster *c, unsigned skip, const char *name);

#endif
