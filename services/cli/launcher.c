/* The `specrepair` command, compiled: `specrepair synth ...` handed to the resident solver
 * without starting Python (about 25 ms of a 0.1 s command here); every other command, and
 * synth whenever no resident takes it, run by Python as `python -P -m services.cli ARGS`.
 *
 * The resident, its directory and the protocol are services/cli/resident.py's; this is its
 * caller's side (`resident.run`) again, and falls back the same ways: no safe directory, no
 * resident, or one out of date -> Python runs the command (and starts a resident); a resident
 * that does not take the request in time -> Python runs it without asking one again.
 *
 * Built by services/cli/launcher.py (scripts/setup runs it), which names the interpreter, the
 * socket and the time a resident has to take a request: -DSPECREPAIR_PYTHON="..."
 * -DSPECREPAIR_SOCKET="synth-XXXXXXXX.sock" -DSPECREPAIR_ANSWER_S=5.
 */
#define _GNU_SOURCE
#include <errno.h>
#include <fcntl.h>
#include <signal.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>
#include <sys/resource.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/time.h>
#include <sys/un.h>
#include <unistd.h>

#ifndef SPECREPAIR_PYTHON
#error "build with -DSPECREPAIR_PYTHON=\"/path/to/python\" (services/cli/launcher.py does)"
#endif
#ifndef SPECREPAIR_SOCKET
#error "build with -DSPECREPAIR_SOCKET=\"synth-XXXXXXXX.sock\" (services/cli/launcher.py does)"
#endif
#ifndef SPECREPAIR_ANSWER_S
#error "build with -DSPECREPAIR_ANSWER_S=SECONDS (resident.ANSWER_S; launcher.py does)"
#endif

#define ENV_NAME "SPECREPAIR_RESIDENT"
#define MAX_REQUEST (1 << 22) /* resident._MAX_REQUEST */

extern char **environ;

static volatile sig_atomic_t command_pid;

/* Python runs the command; `off`: without asking a resident again. argv[1..argc-1] are the
 * command's arguments (none when argc is 0 or 1); the vector handed on ends with NULL. */
static void run_in_python(int argc, char **argv, int off)
{
    int given = argc > 1 ? argc - 1 : 0;
    char **args = calloc((size_t)given + 5, sizeof *args);
    if (args == NULL) {
        perror("specrepair");
        exit(1);
    }
    args[0] = SPECREPAIR_PYTHON;
    args[1] = "-P"; /* not the working directory first on sys.path, as pip's script has it */
    args[2] = "-m";
    args[3] = "services.cli";
    for (int k = 0; k < given; k++)
        args[k + 4] = argv[k + 1];
    args[given + 4] = NULL;
    if (off)
        setenv(ENV_NAME, "0", 1);
    execv(SPECREPAIR_PYTHON, args);
    fprintf(stderr, "specrepair: cannot run %s: %s\n", SPECREPAIR_PYTHON, strerror(errno));
    exit(127);
}

/* resident.enabled: on unless the variable says 0, off, no or false. */
static int enabled(void)
{
    const char *value = getenv(ENV_NAME);
    if (value == NULL)
        return 1;
    while (*value == ' ' || *value == '\t' || *value == '\n')
        value++;
    size_t n = strlen(value);
    while (n > 0 && (value[n - 1] == ' ' || value[n - 1] == '\t' || value[n - 1] == '\n'))
        n--;
    static const char *off[] = {"0", "off", "no", "false"};
    for (size_t k = 0; k < sizeof off / sizeof *off; k++)
        if (n == strlen(off[k]) && strncasecmp(value, off[k], n) == 0)
            return 0;
    return 1;
}

/* resident.socket_path: the socket in a directory only this user may enter; 0 when none. */
static int socket_path(char *path, size_t size)
{
    char folder[4096];
    const char *base = getenv("XDG_RUNTIME_DIR");
    int n = (base != NULL && *base != '\0')
        ? snprintf(folder, sizeof folder, "%s/specrepair", base)
        : snprintf(folder, sizeof folder, "/tmp/specrepair-%u", (unsigned)getuid());
    if (n < 0 || (size_t)n >= sizeof folder)
        return 0;
    struct stat info;
    if (lstat(folder, &info) != 0 || !S_ISDIR(info.st_mode) || info.st_uid != getuid()
        || (info.st_mode & 077) != 0)
        return 0;
    n = snprintf(path, size, "%s/%s", folder, SPECREPAIR_SOCKET);
    return n > 0 && (size_t)n < size;
}

/* The request's bytes: resident._ask's fields, NUL-separated, after 8 bytes of length. */
struct buffer {
    char *data;
    size_t used, size;
};

static void put(struct buffer *b, const char *text, size_t n, int separate)
{
    size_t need = b->used + n + 1;
    if (need > b->size) {
        size_t size = b->size ? b->size : 4096;
        while (size < need)
            size *= 2;
        char *data = realloc(b->data, size);
        if (data == NULL) {
            perror("specrepair");
            exit(1);
        }
        b->data = data;
        b->size = size;
    }
    if (separate && b->used > 8)
        b->data[b->used++] = '\0';
    memcpy(b->data + b->used, text, n);
    b->used += n;
}

static void put_text(struct buffer *b, const char *text)
{
    put(b, text, strlen(text), 1);
}

static long long limit_value(rlim_t value)
{
    return value == RLIM_INFINITY ? -1 : (long long)value; /* as Python's resource gives it */
}

static int request(struct buffer *b, int argc, char **argv)
{
    static const struct {
        const char *name;
        int resource;
    } limits[] = {{"RLIMIT_AS", RLIMIT_AS}, {"RLIMIT_CPU", RLIMIT_CPU},
                  {"RLIMIT_DATA", RLIMIT_DATA}, {"RLIMIT_FSIZE", RLIMIT_FSIZE}};
    char text[4096];
    put(b, "\0\0\0\0\0\0\0\0", 8, 0);
    if (getcwd(text, sizeof text) == NULL)
        return 0;
    put_text(b, text);
    mode_t mask = umask(0);
    umask(mask);
    snprintf(text, sizeof text, "%u", (unsigned)mask);
    put_text(b, text);
    size_t at = 0;
    for (size_t k = 0; k < sizeof limits / sizeof *limits; k++) {
        struct rlimit limit;
        if (getrlimit(limits[k].resource, &limit) != 0)
            return 0;
        at += (size_t)snprintf(text + at, sizeof text - at, "%s%s:%lld:%lld", k ? "," : "",
                               limits[k].name, limit_value(limit.rlim_cur),
                               limit_value(limit.rlim_max));
    }
    put_text(b, text);
    snprintf(text, sizeof text, "%d", argc - 1);
    put_text(b, text);
    for (int k = 1; k < argc; k++)
        put_text(b, argv[k]);
    for (char **entry = environ; *entry != NULL; entry++)
        if (strchr(*entry, '=') != NULL)
            put_text(b, *entry);
    uint64_t size = b->used - 8;
    if (size > MAX_REQUEST)
        return 0;
    for (int k = 7; k >= 0; k--, size >>= 8)
        b->data[k] = (char)(size & 0xff);
    return 1;
}

static int send_all(int fd, const char *data, size_t n)
{
    while (n > 0) {
        ssize_t sent = send(fd, data, n, MSG_NOSIGNAL);
        if (sent < 0 && errno == EINTR)
            continue;
        if (sent <= 0)
            return 0;
        data += sent;
        n -= (size_t)sent;
    }
    return 1;
}

/* Up to n bytes, fewer at the end of the stream or on an error (a timeout among them). */
static size_t read_up_to(int fd, unsigned char *data, size_t n)
{
    size_t got = 0;
    while (got < n) {
        ssize_t r = recv(fd, data + got, n - got, 0);
        if (r < 0 && errno == EINTR)
            continue;
        if (r <= 0)
            break;
        got += (size_t)r;
    }
    return got;
}

static void set_timeout(int fd, int seconds)
{
    struct timeval limit = {.tv_sec = seconds, .tv_usec = 0};
    setsockopt(fd, SOL_SOCKET, SO_RCVTIMEO, &limit, sizeof limit);
    setsockopt(fd, SOL_SOCKET, SO_SNDTIMEO, &limit, sizeof limit);
}

/* The pid of the resident at the other end when it is stopped (SIGSTOP, a debugger), else 0:
 * a stopped process's socket still takes connections but answers none (resident.stopped_peer). */
static long stopped_peer(int fd)
{
    struct ucred peer;
    socklen_t size = sizeof peer;
    if (getsockopt(fd, SOL_SOCKET, SO_PEERCRED, &peer, &size) != 0 || peer.pid <= 0)
        return 0;
    char name[64], stat[512];
    snprintf(name, sizeof name, "/proc/%ld/stat", (long)peer.pid);
    int file = open(name, O_RDONLY | O_CLOEXEC);
    if (file < 0)
        return 0;
    ssize_t n = read(file, stat, sizeof stat - 1);
    close(file);
    if (n <= 0)
        return 0;
    stat[n] = '\0';
    char *end = strrchr(stat, ')');
    if (end == NULL || end[1] != ' ')
        return 0;
    return end[2] == 'T' || end[2] == 't' ? (long)peer.pid : 0;
}

static void pass_on(int signum)
{
    if (command_pid > 0)
        kill((pid_t)command_pid, signum);
}

static int send_streams(int fd)
{
    int fds[3] = {0, 1, 2};
    char go = 'G';
    struct iovec part = {.iov_base = &go, .iov_len = 1};
    union {
        char bytes[CMSG_SPACE(sizeof fds)];
        struct cmsghdr align;
    } control;
    memset(&control, 0, sizeof control);
    struct msghdr message = {.msg_iov = &part, .msg_iovlen = 1,
                             .msg_control = control.bytes, .msg_controllen = sizeof control.bytes};
    struct cmsghdr *header = CMSG_FIRSTHDR(&message);
    header->cmsg_level = SOL_SOCKET;
    header->cmsg_type = SCM_RIGHTS;
    header->cmsg_len = CMSG_LEN(sizeof fds);
    memcpy(CMSG_DATA(header), fds, sizeof fds);
    for (;;) {
        ssize_t sent = sendmsg(fd, &message, MSG_NOSIGNAL);
        if (sent == 1)
            return 1;
        if (sent < 0 && errno == EINTR)
            continue;
        return 0;
    }
}

/* Each closed one of fds 0-2 gets /dev/null, before anything else can take its number (a
 * socket that became fd 1 would be handed on as the command's output); whether stdout was. */
static int keep_standard_fds(void)
{
    int stdout_closed = 0;
    for (int fd = 0; fd <= 2; fd++) {
        if (fcntl(fd, F_GETFD) != -1 || errno != EBADF)
            continue;
        if (fd == 1)
            stdout_closed = 1;
        int opened = open("/dev/null", O_RDWR); /* the lowest free number: this fd */
        if (opened >= 0 && opened != fd) {
            dup2(opened, fd);
            close(opened);
        }
    }
    return stdout_closed;
}

int main(int argc, char **argv)
{
    char path[sizeof ((struct sockaddr_un *)0)->sun_path];
    if (keep_standard_fds()) { /* as services.cli.main says it, for every command */
        const char *command = argc > 1 && argv[1][0] != '-' ? argv[1] : NULL;
        fprintf(stderr, "specrepair%s%s: standard output is closed (give it a file or "
                        "/dev/null)\n", command ? " " : "", command ? command : "");
        return 1;
    }
    if (argc < 2 || strcmp(argv[1], "synth") != 0 || !enabled() || !socket_path(path, sizeof path))
        run_in_python(argc, argv, 0);
    int fd = socket(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0);
    struct sockaddr_un address = {.sun_family = AF_UNIX};
    memcpy(address.sun_path, path, strlen(path) + 1);
    if (fd < 0 || connect(fd, (struct sockaddr *)&address, sizeof address) != 0)
        run_in_python(argc, argv, 0); /* no resident: Python starts one */
    long stopped = stopped_peer(fd);
    if (stopped) { /* it would take nothing until continued: not worth its answer time */
        close(fd);
        fprintf(stderr, "specrepair synth: the resident solver (pid %ld) is stopped; running the "
                        "command without it\n", stopped);
        run_in_python(argc, argv, 1);
    }
    struct buffer b = {0};
    if (!request(&b, argc, argv))
        run_in_python(argc, argv, 1);
    set_timeout(fd, SPECREPAIR_ANSWER_S);
    unsigned char started[9];
    errno = 0;
    size_t got = send_all(fd, b.data, b.used) ? read_up_to(fd, started, sizeof started) : 0;
    if (got == 1 && started[0] == 'X') {
        close(fd);
        run_in_python(argc, argv, 0); /* out of date: it left, Python starts a new one */
    }
    if (got != sizeof started || started[0] != 'P') {
        if (got == 0 && (errno == EAGAIN || errno == EWOULDBLOCK))
            fprintf(stderr, "specrepair synth: the resident solver did not answer within %d s; "
                            "running the command without it\n", SPECREPAIR_ANSWER_S);
        close(fd);
        run_in_python(argc, argv, 1);
    }
    uint64_t pid = 0;
    for (int k = 1; k < 9; k++)
        pid = pid << 8 | started[k];
    command_pid = (sig_atomic_t)pid;
    struct sigaction action = {.sa_handler = pass_on}; /* no SA_RESTART: reads see EINTR */
    sigemptyset(&action.sa_mask);
    sigaction(SIGINT, &action, NULL);
    sigaction(SIGTERM, &action, NULL);
    unsigned char answer[5];
    got = 0;
    if (send_streams(fd)) {
        set_timeout(fd, 0);
        got = read_up_to(fd, answer, sizeof answer);
    }
    free(b.data);
    if (got != sizeof answer || answer[0] != 'S') {
        fprintf(stderr, "specrepair synth: the resident solver stopped before it answered\n");
        return 1;
    }
    uint32_t status = (uint32_t)answer[1] << 24 | (uint32_t)answer[2] << 16
                      | (uint32_t)answer[3] << 8 | answer[4];
    return (int)(int32_t)status;
}
