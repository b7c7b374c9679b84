#pragma once
// Atomic file output: write to a temporary file beside the target, flush, then rename over
// it, so a failed or interrupted run never leaves a half-written file.
//
// For a set of files that must appear together (a calibration's outputs): write each one
// to make_staging_path(target) first, then commit_staged_files() renames them all into
// place, or, if any rename fails, puts the previous targets back; discard_staged_files()
// removes the staged files when a later write failed.

#include <string>
#include <vector>

namespace circlecal {

// Throws circlecal::Error naming the file on any failure; the target is then untouched.
void write_file_atomically(const std::string& path, const std::string& contents);

struct StagedFile {
  std::string staged;  // written, complete, in the target's directory
  std::string target;
};

// Reserves a fresh name in `target`'s directory, DIR/.NAME.staged.XXXXXX, created empty
// (so that no other process takes it). Throws circlecal::Error naming the target when the
// directory cannot be written.
std::string make_staging_path(const std::string& target);

// Renames every staged file onto its target, in order. On a failure, the targets renamed
// so far get their previous contents back (or are removed if they did not exist before),
// every staged file is removed, and circlecal::Error names the file that failed: the
// directory then holds exactly what it held before. Hard links keep each previous target
// until the end, so at no time is a target missing that existed before.
void commit_staged_files(const std::vector<StagedFile>& files);

// Removes the staged files (those that exist); never throws.
void discard_staged_files(const std::vector<StagedFile>& files) noexcept;

}  // namespace circlecal
