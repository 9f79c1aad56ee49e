# The mission library on its own: missions, replays, reports, settings, planning.
pipeslam_test(simulator_test simulator_test.cpp pipeslam_mission)
pipeslam_test(estimator_settings_test estimator_settings_test.cpp pipeslam_mission)
pipeslam_test(quality_verdict_test quality_verdict_test.cpp pipeslam_mission)
pipeslam_test(inspection_report_test inspection_report_test.cpp pipeslam_mission)
pipeslam_test(estimator_report_test estimator_report_test.cpp pipeslam_mission)
pipeslam_test(report_schema_test report_schema_test.cpp pipeslam_mission)
