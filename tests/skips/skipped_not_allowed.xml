<?xml version="1.0" encoding="UTF-8"?>
<!-- The JUnit file of ctest -R '^(test_io|test_io_akit)$' without DVLINIT_AKIT_DIR (CTest 3.25),
     the output shortened: an A-KIT test skipped that tests/skips/allowed_skips.txt does not allow. -->
<testsuite name="(empty)"
	tests="2"
	failures="0"
	disabled="0"
	skipped="1"
	hostname=""
	time="0"
	timestamp="2026-12-22T12:17:59"
	>
	<testcase name="test_io" classname="test_io" time="0.256787" status="run">
		<system-out>All tests passed (2236 assertions in 24 test cases)
</system-out>
	</testcase>
	<testcase name="test_io_akit" classname="test_io_akit" time="0.0107581" status="notrun">
		<skipped message="SKIP_RETURN_CODE=77"/>
		<system-out>/work/main/tests/test_io.cpp:107: 
warning:
  SKIPPED: DVLINIT_AKIT_DIR is not set; this test needs the A-KIT data
</system-out>
	</testcase>
</testsuite>
