# Warning and sanitizer flags shared by every safetrack target. Targets opt in with
# safetrack_target_defaults(<target>) so third-party code keeps its own flags.
set(SAFETRACK_SANITIZER_FLAGS "")
if(SAFETRACK_SANITIZE_ADDRESS)
  set(SAFETRACK_SANITIZER_FLAGS -fsanitize=address,undefined -fno-sanitize-recover=undefined
                                -fno-omit-frame-pointer)
elseif(SAFETRACK_SANITIZE_THREAD)
  set(SAFETRACK_SANITIZER_FLAGS -fsanitize=thread -fno-omit-frame-pointer)
  # TSan cannot model std::atomic_thread_fence (the CAN link's seqlock uses one); GCC says so
  # with -Wtsan. Keep the warning visible, but not fatal under SAFETRACK_WERROR.
  add_compile_options(-Wno-error=tsan)
endif()
# Sanitizers must cover every object of a process, third-party code included.
add_compile_options(${SAFETRACK_SANITIZER_FLAGS})
add_link_options(${SAFETRACK_SANITIZER_FLAGS})

function(safetrack_target_defaults target)
  target_compile_options(${target} PRIVATE -Wall -Wextra -Wpedantic)
  if(SAFETRACK_WERROR)
    target_compile_options(${target} PRIVATE -Werror)
  endif()
endfunction()
