<?xml version='1.0' encoding='UTF-8'?>
<dataset>
<name>partfit annotations</name>
<comment>Written by partfit 0.1.0.</comment>
<images>
  <image file='rubik_0001.jpg' width='800' height='600' kind='cube'>
    <box top='0' left='0' width='0' height='0' parts='7'>
      <label>cube</label>
      <part name='0' x='335' y='416'/>
      <part name='1' x='255' y='317'/>
      <part name='2' x='195' y='430'/>
      <part name='3' x='265' y='537'/>
      <part name='4' x='370' y='507'/>
      <part name='5' x='435' y='404'/>
      <part name='6' x='355' y='322'/>
    </box>
  </image>
  <image file='rubik_0002.jpg' width='800' height='600' kind='cube'>
    <box top='0' left='0' width='0' height='0' parts='7'>
      <label>cube</label>
      <part name='0' x='192' y='424'/>
      <part name='1' x='266' y='318'/>
      <part name='2' x='283' y='408'/>
      <part name='3' x='344' y='321'/>
      <part name='4' x='271' y='249'/>
      <part name='5' x='188' y='234'/>
      <part name='6' x='123' y='335'/>
    </box>
  </image>
  <image file='rubik_0003.jpg' width='800' height='600' kind='cube'>
    <box top='0' left='0' width='0' height='0' parts='7'>
      <label>cube</label>
      <part name='0' x='223' y='282'/>
      <part name='1' x='276' y='341'/>
      <part name='2' x='342' y='341'/>
      <part name='3' x='234' y='421'/>
      <part name='4' x='181' y='360'/>
      <part name='5' x='302' y='410'/>
      <part name='6' x='293' y='287'/>
    </box>
  </image>
  <image file='rubik_0004.jpg' width='800' height='600' kind='cube'>
    <box top='0' left='0' width='0' height='0' parts='7'>
      <label>cube</label>
      <part name='0' x='209' y='186'/>
      <part name='1' x='255' y='287'/>
      <part name='2' x='171' y='362'/>
      <part name='3' x='134' y='263'/>
      <part name='4' x='336' y='302'/>
      <part name='5' x='294' y='219'/>
      <part name='6' x='263' y='367'/>
    </box>
  </image>
  <image file='rubik_0005.jpg' width='800' height='600' kind='cube'>
    <box top='0' left='0' width='0' height='0' parts='7'>
      <label>cube</label>
      <part name='0' x='421' y='251'/>
      <part name='1' x='392' y='167'/>
      <part name='2' x='593' y='253'/>
      <part name='3' x='537' y='164'/>
      <part name='4' x='550' y='373'/>
      <part name='5' x='404' y='377'/>
      <part name='6' x='385' y='288'/>
    </box>
  </image>
  <image file='rubik_0006.jpg' width='800' height='600' kind='cube'>
    <box top='0' left='0' width='0' height='0' parts='7'>
      <label>cube</label>
      <part name='0' x='336' y='245'/>
      <part name='1' x='237' y='137'/>
      <part name='2' x='158' y='280'/>
      <part name='3' x='240' y='402'/>
      <part name='4' x='365' y='390'/>
      <part name='5' x='448' y='260'/>
      <part name='6' x='349' y='178'/>
    </box>
  </image>
  <image file='rubik_0007.jpg' width='800' height='600' kind='cube'>
    <box top='0' left='0' width='0' height='0' parts='7'>
      <label>cube</label>
      <part name='0' x='313' y='132'/>
      <part name='1' x='355' y='327'/>
      <part name='2' x='229' y='401'/>
      <part name='3' x='199' y='229'/>
      <part name='4' x='492' y='336'/>
      <part name='5' x='438' y='182'/>
      <part name='6' x='367' y='401'/>
    </box>
  </image>
  <image file='rubik_0008.jpg' width='800' height='600' kind='cube'>
    <box top='0' left='0' width='0' height='0' parts='7'>
      <label>cube</label>
      <part name='0' x='250' y='293'/>
      <part name='1' x='215' y='134'/>
      <part name='2' x='344' y='316'/>
      <part name='3' x='306' y='190'/>
      <part name='4' x='115' y='355'/>
      <part name='5' x='95' y='208'/>
      <part name='6' x='232' y='373'/>
    </box>
  </image>
  <image file='rubik_0009.jpg' width='800' height='600' kind='cube'>
    <box top='0' left='0' width='0' height='0' parts='7'>
      <label>cube</label>
      <part name='0' x='321' y='315'/>
      <part name='1' x='408' y='344'/>
      <part name='2' x='159' y='426'/>
      <part name='3' x='281' y='428'/>
      <part name='4' x='245' y='147'/>
      <part name='5' x='107' y='258'/>
      <part name='6' x='338' y='210'/>
    </box>
  </image>
  <image file='rubik_0010.jpg' width='800' height='600' kind='cube'>
    <box top='0' left='0' width='0' height='0' parts='7'>
      <label>cube</label>
      <part name='0' x='426' y='346'/>
      <part name='1' x='447' y='239'/>
      <part name='2' x='317' y='358'/>
      <part name='3' x='346' y='258'/>
      <part name='4' x='481' y='403'/>
      <part name='5' x='381' y='411'/>
      <part name='6' x='491' y='308'/>
    </box>
  </image>
  <image file='rubik_0011.jpg' width='800' height='600' kind='cube'>
    <box top='0' left='0' width='0' height='0' parts='7'>
      <label>cube</label>
      <part name='0' x='506' y='413'/>
      <part name='1' x='414' y='381'/>
      <part name='2' x='322' y='454'/>
      <part name='3' x='420' y='476'/>
      <part name='4' x='308' y='348'/>
      <part name='5' x='383' y='276'/>
      <part name='6' x='468' y='315'/>
    </box>
  </image>
  <image file='rubik_0012.jpg' width='800' height='600' kind='cube'>
    <box top='0' left='0' width='0' height='0' parts='7'>
      <label>cube</label>
      <part name='0' x='552' y='465'/>
      <part name='1' x='451' y='543'/>
      <part name='2' x='345' y='463'/>
      <part name='3' x='439' y='375'/>
      <part name='4' x='445' y='313'/>
      <part name='5' x='369' y='389'/>
      <part name='6' x='532' y='368'/>
    </box>
  </image>
  <image file='rubik_0013.jpg' width='800' height='600' kind='cube'>
    <box top='0' left='0' width='0' height='0' parts='7'>
      <label>cube</label>
      <part name='0' x='430' y='347'/>
      <part name='1' x='346' y='419'/>
      <part name='2' x='404' y='538'/>
      <part name='3' x='503' y='473'/>
      <part name='4' x='493' y='346'/>
      <part name='5' x='556' y='456'/>
      <part name='6' x='495' y='499'/>
    </box>
  </image>
  <image file='rubik_0014.jpg' width='800' height='600' kind='cube'>
    <box top='0' left='0' width='0' height='0' parts='7'>
      <label>cube</label>
      <part name='0' x='489' y='294'/>
      <part name='1' x='379' y='360'/>
      <part name='2' x='468' y='475'/>
      <part name='3' x='586' y='394'/>
      <part name='4' x='555' y='451'/>
      <part name='5' x='458' y='522'/>
      <part name='6' x='383' y='420'/>
    </box>
  </image>
  <image file='rubik_0015.jpg' width='800' height='600' kind='cube'>
    <box top='0' left='0' width='0' height='0' parts='7'>
      <label>cube</label>
      <part name='0' x='540' y='392'/>
      <part name='1' x='347' y='387'/>
      <part name='2' x='307' y='480'/>
      <part name='3' x='465' y='480'/>
      <part name='4' x='328' y='238'/>
      <part name='5' x='294' y='340'/>
      <part name='6' x='483' y='252'/>
    </box>
  </image>
  <image file='rubik_0016.jpg' width='800' height='600' kind='cube'>
    <box top='0' left='0' width='0' height='0' parts='7'>
      <label>cube</label>
      <part name='0' x='456' y='219'/>
      <part name='1' x='339' y='291'/>
      <part name='2' x='274' y='276'/>
      <part name='3' x='375' y='221'/>
      <part name='4' x='497' y='344'/>
      <part name='5' x='394' y='423'/>
      <part name='6' x='322' y='386'/>
    </box>
  </image>
  <image file='rubik_0017.jpg' width='800' height='600' kind='cube'>
    <box top='0' left='0' width='0' height='0' parts='7'>
      <label>cube</label>
      <part name='0' x='624' y='155'/>
      <part name='1' x='522' y='197'/>
      <part name='2' x='439' y='198'/>
      <part name='3' x='465' y='313'/>
      <part name='4' x='550' y='334'/>
      <part name='5' x='647' y='282'/>
      <part name='6' x='527' y='167'/>
    </box>
  </image>
  <image file='rubik_0018.jpg' width='800' height='600' kind='cube'>
    <box top='0' left='0' width='0' height='0' parts='7'>
      <label>cube</label>
      <part name='0' x='350' y='351'/>
      <part name='1' x='371' y='420'/>
      <part name='2' x='292' y='413'/>
      <part name='3' x='278' y='338'/>
      <part name='4' x='238' y='391'/>
      <part name='5' x='249' y='464'/>
      <part name='6' x='327' y='470'/>
    </box>
  </image>
  <image file='rubik_0019.jpg' width='800' height='600' kind='cube'>
    <box top='0' left='0' width='0' height='0' parts='7'>
      <label>cube</label>
      <part name='0' x='312' y='307'/>
      <part name='1' x='240' y='294'/>
      <part name='2' x='231' y='265'/>
      <part name='3' x='260' y='226'/>
      <part name='4' x='249' y='202'/>
      <part name='5' x='332' y='241'/>
      <part name='6' x='315' y='219'/>
    </box>
  </image>
  <image file='rubik_0020.jpg' width='800' height='600' kind='cube'>
    <box top='0' left='0' width='0' height='0' parts='7'>
      <label>cube</label>
      <part name='0' x='583' y='228'/>
      <part name='1' x='528' y='226'/>
      <part name='2' x='501' y='209'/>
      <part name='3' x='568' y='287'/>
      <part name='4' x='513' y='285'/>
      <part name='5' x='488' y='264'/>
      <part name='6' x='550' y='213'/>
    </box>
  </image>
  <image file='rubik_0021.jpg' width='800' height='600' kind='cube'>
    <box top='0' left='0' width='0' height='0' parts='7'>
      <label>cube</label>
      <part name='0' x='676' y='212'/>
      <part name='1' x='552' y='221'/>
      <part name='2' x='515' y='86'/>
      <part name='3' x='631' y='91'/>
      <part name='4' x='484' y='276'/>
      <part name='5' x='455' y='164'/>
      <part name='6' x='590' y='269'/>
    </box>
  </image>
  <image file='rubik_0022.jpg' width='800' height='600' kind='cube'>
    <box top='0' left='0' width='0' height='0' parts='7'>
      <label>cube</label>
      <part name='0' x='430' y='134'/>
      <part name='1' x='309' y='133'/>
      <part name='2' x='316' y='255'/>
      <part name='3' x='440' y='253'/>
      <part name='4' x='309' y='279'/>
      <part name='5' x='412' y='279'/>
      <part name='6' x='303' y='184'/>
    </box>
  </image>
  <image file='rubik_0023.jpg' width='800' height='600' kind='cube'>
    <box top='0' left='0' width='0' height='0' parts='7'>
      <label>cube</label>
      <part name='0' x='486' y='115'/>
      <part name='1' x='374' y='123'/>
      <part name='2' x='390' y='241'/>
      <part name='3' x='505' y='229'/>
      <part name='4' x='370' y='260'/>
      <part name='5' x='356' y='162'/>
      <part name='6' x='466' y='254'/>
    </box>
  </image>
  <image file='rubik_0024.jpg' width='800' height='600' kind='cube'>
    <box top='0' left='0' width='0' height='0' parts='7'>
      <label>cube</label>
      <part name='0' x='431' y='385'/>
      <part name='1' x='434' y='259'/>
      <part name='2' x='363' y='430'/>
      <part name='3' x='376' y='322'/>
      <part name='4' x='560' y='426'/>
      <part name='5' x='552' y='299'/>
      <part name='6' x='473' y='464'/>
    </box>
  </image>
  <image file='rubik_0025.jpg' width='800' height='600' kind='cube'>
    <box top='0' left='0' width='0' height='0' parts='7'>
      <label>cube</label>
      <part name='0' x='419' y='213'/>
      <part name='1' x='390' y='330'/>
      <part name='2' x='303' y='381'/>
      <part name='3' x='340' y='274'/>
      <part name='4' x='415' y='451'/>
      <part name='5' x='511' y='407'/>
      <part name='6' x='540' y='294'/>
    </box>
  </image>
  <image file='rubik_0026.jpg' width='800' height='600' kind='cube'>
    <box top='0' left='0' width='0' height='0' parts='7'>
      <label>cube</label>
      <part name='0' x='416' y='418'/>
      <part name='1' x='344' y='441'/>
      <part name='2' x='354' y='320'/>
      <part name='3' x='421' y='277'/>
      <part name='4' x='528' y='310'/>
      <part name='5' x='537' y='441'/>
      <part name='6' x='451' y='467'/>
    </box>
  </image>
  <image file='rubik_0027.jpg' width='800' height='600' kind='cube'>
    <box top='0' left='0' width='0' height='0' parts='7'>
      <label>cube</label>
      <part name='0' x='414' y='248'/>
      <part name='1' x='342' y='318'/>
      <part name='2' x='348' y='418'/>
      <part name='3' x='437' y='351'/>
      <part name='4' x='535' y='393'/>
      <part name='5' x='505' y='292'/>
      <part name='6' x='436' y='450'/>
    </box>
  </image>
  <image file='rubik_0028.jpg' width='400' height='400' kind='cube'>
    <box top='0' left='0' width='0' height='0' parts='7'>
      <label>cube</label>
      <part name='0' x='205' y='391'/>
      <part name='1' x='4' y='315'/>
      <part name='2' x='3' y='55'/>
      <part name='3' x='206' y='117'/>
      <part name='4' x='397' y='58'/>
      <part name='5' x='200' y='0'/>
      <part name='6' x='393' y='316'/>
    </box>
  </image>
  <image file='rubik_0029.jpg' width='800' height='600' kind='cube'>
    <box top='0' left='0' width='0' height='0' parts='7'>
      <label>cube</label>
      <part name='0' x='110' y='187'/>
      <part name='1' x='237' y='138'/>
      <part name='2' x='310' y='183'/>
      <part name='3' x='337' y='304'/>
      <part name='4' x='264' y='288'/>
      <part name='5' x='132' y='331'/>
      <part name='6' x='232' y='341'/>
    </box>
  </image>
  <image file='rubik_0030.jpg' width='800' height='600' kind='cube'>
    <box top='0' left='0' width='0' height='0' parts='7'>
      <label>cube</label>
      <part name='0' x='306' y='131'/>
      <part name='1' x='163' y='200'/>
      <part name='2' x='212' y='349'/>
      <part name='3' x='361' y='282'/>
      <part name='4' x='405' y='301'/>
      <part name='5' x='292' y='360'/>
      <part name='6' x='356' y='183'/>
    </box>
  </image>
  <image file='rubik_0031.jpg' width='800' height='600' kind='cube'>
    <box top='0' left='0' width='0' height='0' parts='7'>
      <label>cube</label>
      <part name='0' x='358' y='438'/>
      <part name='1' x='265' y='455'/>
      <part name='2' x='193' y='378'/>
      <part name='3' x='288' y='377'/>
      <part name='4' x='214' y='573'/>
      <part name='5' x='148' y='487'/>
      <part name='6' x='315' y='542'/>
    </box>
  </image>
  <image file='rubik_0032.jpg' width='800' height='600' kind='cube'>
    <box top='0' left='0' width='0' height='0' parts='7'>
      <label>cube</label>
      <part name='0' x='313' y='190'/>
      <part name='1' x='330' y='365'/>
      <part name='2' x='228' y='399'/>
      <part name='3' x='224' y='249'/>
      <part name='4' x='456' y='373'/>
      <part name='5' x='434' y='226'/>
      <part name='6' x='353' y='408'/>
    </box>
  </image>
  <image file='rubik_0033.jpg' width='800' height='600' kind='cube'>
    <box top='0' left='0' width='0' height='0' parts='7'>
      <label>cube</label>
      <part name='0' x='442' y='283'/>
      <part name='1' x='291' y='282'/>
      <part name='2' x='233' y='421'/>
      <part name='3' x='305' y='584'/>
      <part name='4' x='382' y='448'/>
      <part name='5' x='463' y='530'/>
      <part name='6' x='548' y='412'/>
    </box>
  </image>
  <image file='rubik_0034.jpg' width='800' height='600' kind='cube'>
    <box top='0' left='0' width='0' height='0' parts='7'>
      <label>cube</label>
      <part name='0' x='390' y='206'/>
      <part name='1' x='314' y='254'/>
      <part name='2' x='318' y='367'/>
      <part name='3' x='395' y='328'/>
      <part name='4' x='477' y='239'/>
      <part name='5' x='492' y='350'/>
      <part name='6' x='411' y='382'/>
    </box>
  </image>
  <image file='rubik_0035.jpg' width='800' height='600' kind='cube'>
    <box top='0' left='0' width='0' height='0' parts='7'>
      <label>cube</label>
      <part name='0' x='428' y='334'/>
      <part name='1' x='312' y='326'/>
      <part name='2' x='273' y='204'/>
      <part name='3' x='385' y='229'/>
      <part name='4' x='212' y='288'/>
      <part name='5' x='235' y='402'/>
      <part name='6' x='352' y='405'/>
    </box>
  </image>
  <image file='rubik_0036.jpg' width='800' height='600' kind='cube'>
    <box top='0' left='0' width='0' height='0' parts='7'>
      <label>cube</label>
      <part name='0' x='324' y='331'/>
      <part name='1' x='268' y='364'/>
      <part name='2' x='364' y='400'/>
      <part name='3' x='409' y='363'/>
      <part name='4' x='351' y='495'/>
      <part name='5' x='258' y='458'/>
      <part name='6' x='394' y='444'/>
    </box>
  </image>
  <image file='rubik_0037.jpg' width='800' height='600' kind='cube'>
    <box top='0' left='0' width='0' height='0' parts='7'>
      <label>cube</label>
      <part name='0' x='440' y='273'/>
      <part name='1' x='363' y='248'/>
      <part name='2' x='263' y='321'/>
      <part name='3' x='305' y='451'/>
      <part name='4' x='419' y='384'/>
      <part name='5' x='489' y='388'/>
      <part name='6' x='389' y='443'/>
    </box>
  </image>
  <image file='rubik_0038.jpg' width='800' height='600' kind='cube'>
    <box top='0' left='0' width='0' height='0' parts='7'>
      <label>cube</label>
      <part name='0' x='469' y='173'/>
      <part name='1' x='430' y='259'/>
      <part name='2' x='336' y='255'/>
      <part name='3' x='380' y='178'/>
      <part name='4' x='382' y='322'/>
      <part name='5' x='472' y='328'/>
      <part name='6' x='502' y='244'/>
    </box>
  </image>
  <image file='rubik_0039.jpg' width='800' height='600' kind='cube'>
    <box top='0' left='0' width='0' height='0' parts='7'>
      <label>cube</label>
      <part name='0' x='87' y='74'/>
      <part name='1' x='5' y='27'/>
      <part name='2' x='233' y='36'/>
      <part name='3' x='132' y='0'/>
      <part name='4' x='94' y='238'/>
      <part name='5' x='19' y='161'/>
      <part name='6' x='222' y='179'/>
    </box>
  </image>
  <image file='rubik_0040.jpg' width='800' height='600' kind='cube'>
    <box top='0' left='0' width='0' height='0' parts='7'>
      <label>cube</label>
      <part name='0' x='458' y='168'/>
      <part name='1' x='548' y='186'/>
      <part name='2' x='487' y='237'/>
      <part name='3' x='396' y='213'/>
      <part name='4' x='409' y='301'/>
      <part name='5' x='496' y='329'/>
      <part name='6' x='546' y='275'/>
    </box>
  </image>
</images>
</dataset>
