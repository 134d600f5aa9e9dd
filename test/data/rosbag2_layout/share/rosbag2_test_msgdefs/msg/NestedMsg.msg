# a bare name and a nested type
BasicMsg first
rosbag2_test_msgdefs/ComplexMsg[] nested
uint8 KIND=3
string note
