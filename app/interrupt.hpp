#pragma once
// Ctrl-C (SIGINT): the handler only sets a flag. Long stages poll it (batch detection
// between images, the pipeline between stages) and unwind with Interrupted, which main()
// turns into "interrupted, nothing written" and exit code 130; the one stage that must
// not be split, the final renames of the outputs, runs with SIGINT blocked.

#include <exception>
#include <signal.h>

namespace circlecal::app {

constexpr int kExitInterrupted = 130;  // 128 + SIGINT, as shells report it

// Installs the SIGINT handler (idempotent).
void install_interrupt_handler();
// True once SIGINT has arrived.
bool interrupted();
// Throws Interrupted if interrupted().
void throw_if_interrupted();

struct Interrupted : std::exception {
  const char* what() const noexcept override { return "interrupted"; }
};

// Blocks SIGINT for the calling thread while alive; a SIGINT that arrives meanwhile is
// delivered (and sets the flag) when the block ends.
class SigintBlock {
 public:
  SigintBlock();
  ~SigintBlock();
  SigintBlock(const SigintBlock&) = delete;
  SigintBlock& operator=(const SigintBlock&) = delete;

 private:
  sigset_t previous_;
};

}  // namespace circlecal::app
