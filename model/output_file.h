#pragma once
// Every file qcar writes goes through WriteOutputFile, so that one set of
// rules protects what is already on the user's disk:
//
//  - "-" is standard output.
//  - Nothing is half-written: the content goes to a temporary file created
//    with O_EXCL (mkstemp) in the target's directory, is fsync'd and renamed
//    over the target; on any failure the temporary file is removed.
//  - A symbolic link is followed: its target (a regular file) is replaced and
//    the link stays as it was. A link to nothing is refused.
//  - Only regular files are replaced. A directory, device, FIFO or socket,
//    also one behind a link (/dev/stdout, /dev/null), is refused: an atomic
//    rename would put a plain file in its place.
//  - A read-only file (no write permission for us, or no write bit at all -
//    root can write anything, so the bits are what says "keep") is replaced
//    only with `force`.
//  - An input is never replaced. When input recording is on (the qcar
//    program turns it on), every file ReadFile opened is remembered by device
//    and inode, and an output that is the same file - by its own name, a hard
//    link or a symlink - is refused.
//
// A replaced file keeps its permission bits (and, when we are root, its
// owner). Atomic replacement gives the path a new inode: other hard links to
// the old file keep the old content.

#include <string>

namespace qcar::model {

struct OutputOptions {
  bool force = false;  // replace a read-only file
  // The option that named the file ("--json"), for messages; may be empty.
  std::string option;
};

bool IsStandardOutput(const std::string& path);

// Checks that `path` may be written under the rules above, without writing
// it: for a command to call before its work, so that a sweep does not run for
// an hour and then refuse its output. Also checks that the target's directory
// exists. Throws InputError naming the path and the option.
void CheckOutputFile(const std::string& path, const OutputOptions& options = {});

// Writes `content` to `path` under the rules above (checked again right before
// the rename). Throws InputError naming the path and the option.
void WriteOutputFile(const std::string& path, const std::string& content,
                     const OutputOptions& options = {});

// Makes standard output the property of "-": from now on whatever the process
// prints to standard output (tables, progress) goes to standard error, and
// only WriteOutputFile("-") reaches the real standard output, so that
// `qcar sim ... --json - | jq` sees pure JSON. Idempotent.
void ReserveStandardOutput();

// Input recording (off by default, so that a library caller that reads a file
// and writes it back on purpose is not stopped). Turning it off forgets the
// files recorded so far.
void RecordInputFiles(bool on);
// Remembers the file open on `fd` as an input, when recording is on.
// Called by ReadFile for every file it reads.
void NoteInputFile(int fd, const std::string& path);

}  // namespace qcar::model
