# The web console (issue 18): the API against a real civetweb server on a
# free loopback port, over a real design session.
cairn_add_test(web_api_test SOURCES web_api_test.cc LIBS cairn_web LABELS web)
