// prosody: holds SIGINT and SIGTERM, then becomes prosody-engine (beside it), which takes them as soon
// as its handlers are in. Without this, a signal in the 40-70 ms the dynamic loader spends mapping
// the engine's 150 shared libraries met no handler and killed it (143); held, it waits in the
// kernel and arrives as a stop (75). The launcher itself links only libc and starts in about a
// millisecond. execv keeps the pid, the arguments and the mask, so schedulers see one process.
#include <signal.h>
#include <unistd.h>

#include <cerrno>
#include <climits>
#include <cstdio>
#include <cstdlib>
#include <cstring>

int main(int, char** argv) {
  sigset_t held;
  sigemptyset(&held);
  sigaddset(&held, SIGINT);
  sigaddset(&held, SIGTERM);
  sigprocmask(SIG_BLOCK, &held, nullptr);
  setenv("PROSODY_SIGNALS_HELD", "1", 1);  // the engine releases them once it can take them

  char engine[PATH_MAX];
  const ssize_t n = readlink("/proc/self/exe", engine, sizeof engine - 32);
  if (n <= 0) {
    std::fprintf(stderr, "prosody: cannot find its own executable (%s)\n", std::strerror(errno));
    return 70;
  }
  engine[n] = '\0';
  char* slash = std::strrchr(engine, '/');
  std::strcpy(slash ? slash + 1 : engine, "prosody-engine");
  execv(engine, argv);
  std::fprintf(stderr, "prosody: cannot run %s (%s)\n", engine, std::strerror(errno));
  return errno == ENOENT ? 69 : 70;
}
