<?xml version='1.0' encoding='ISO-8859-1'?>
<?xml-stylesheet type='text/xsl' href='image_metadata_stylesheet.xsl'?>
<dataset>
<name>imglab dataset</name>
<comment>Created by imglab tool.</comment>
<images>
  <image file='images/2008_002470.jpg'>
    <box top='181' left='274' width='52' height='53' difficult='1'>
      <label> cube </label>
      <part name='0' x='300' y='200'/>
      <part name='6' x = "310" y='-20'></part>
    </box>
    <box top='10' left='20' width='30' height='40' ignore='1'/>
    <!-- <box top='x'/> is a comment -->
  </image>
  <image file='b&amp;w &#x263A;&#65;.png' width='640' height='480' kind='impossible'>
    <box top='0' left='0' width='5' height='5' parts='7'><label><![CDATA[c<b>]]>&lt;</label><unknown a='1'><part name='1' x='1' y='1'/></unknown></box>
  </image>
</images>
</dataset>
