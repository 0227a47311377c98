# Writes OUT, a C file defining rid_openapi_json[] (NUL-terminated) and its length, from IN.
# Run as: cmake -DIN=<file> -DOUT=<file.c> -P embed.cmake
file(READ ${IN} hex HEX)
string(LENGTH "${hex}" n)
math(EXPR len "${n} / 2")
string(REGEX REPLACE "([0-9a-f][0-9a-f])" "0x\\1," body "${hex}")
string(REGEX REPLACE "(0x..,0x..,0x..,0x..,0x..,0x..,0x..,0x..,0x..,0x..,0x..,0x..,)" "\\1\n" body "${body}")
file(WRITE ${OUT} "/* generated from server/openapi.json by server/embed.cmake; do not edit */\n"
     "#include \"openapi.h\"\n"
     "const char rid_openapi_json[] = {\n${body}0x00};\n"
     "const size_t rid_openapi_json_len = ${len};\n")
