# One function sets the warnings of every calibformer target (kiss-icp style).
function(calibformer_set_warnings target)
  target_compile_options(${target} PRIVATE -Wall -Wextra -Wpedantic -Wno-unused-parameter)
  if(CALIBFORMER_WERROR)
    target_compile_options(${target} PRIVATE -Werror)
  endif()
  if(CALIBFORMER_SANITIZE)
    target_compile_options(${target} PRIVATE -fsanitize=address,undefined -fno-sanitize-recover=undefined
                                             -fno-omit-frame-pointer)
    target_link_options(${target} PRIVATE -fsanitize=address,undefined)
  endif()
endfunction()
