reloc_add_gtest(test_mapbase SOURCES test_mapbase.cpp LIBS reloc_mapbase_lib)
