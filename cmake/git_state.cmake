# Writes OUT, a header with the git commit dsf is built from, for its
# provenance (src/dsf/experiments/provenance.cc: `dsf --version`,
# summary.json). Run at every build (the dsf_git_state target), so the
# commit is the one built, not the one last configured; the file is
# rewritten only when its text changes, so an unchanged commit recompiles
# nothing. DSF_GIT_COMMIT is "unknown" without git or outside a checkout;
# DSF_GIT_DIRTY is 1 when tracked files differ from the commit, 0 when they
# do not, -1 when unknown.
cmake_minimum_required(VERSION 3.20)
set(commit "unknown")
set(dirty -1)
if(GIT_EXECUTABLE)
  execute_process(COMMAND ${GIT_EXECUTABLE} rev-parse HEAD
                  WORKING_DIRECTORY ${SOURCE_DIR}
                  OUTPUT_VARIABLE git_commit RESULT_VARIABLE git_rc
                  OUTPUT_STRIP_TRAILING_WHITESPACE ERROR_QUIET)
  if(git_rc EQUAL 0 AND git_commit)
    set(commit "${git_commit}")
    execute_process(COMMAND ${GIT_EXECUTABLE} status --porcelain
                            --untracked-files=no
                    WORKING_DIRECTORY ${SOURCE_DIR}
                    OUTPUT_VARIABLE git_changes RESULT_VARIABLE git_rc
                    ERROR_QUIET)
    if(git_rc EQUAL 0)
      if(git_changes)
        set(dirty 1)
      else()
        set(dirty 0)
      endif()
    endif()
  endif()
endif()
set(text "// Written by cmake/git_state.cmake at build time.
#define DSF_GIT_COMMIT \"${commit}\"
#define DSF_GIT_DIRTY ${dirty}
")
set(old "")
if(EXISTS "${OUT}")
  file(READ "${OUT}" old)
endif()
if(NOT old STREQUAL text)
  file(WRITE "${OUT}" "${text}")
endif()
