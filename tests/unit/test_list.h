/*  test_list.h - every unit test, in the order the runner runs them.
    Add a test here and define `void test_NAME (void)` in its module's file. */
FF_TEST (number_format_round_trips)
FF_TEST (terrain_ascii_reads_thesis_format)
FF_TEST (terrain_ascii_errors_name_file_and_line)
FF_TEST (terrain_ascii_rejects_long_lines_and_nul)
FF_TEST (terrain_limit_is_enforced)
FF_TEST (terrain_formats_round_trip_with_one_id)
FF_TEST (terrain_binary_damage_is_detected)
FF_TEST (terrain_id_validation)
